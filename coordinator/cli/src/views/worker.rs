//! The workers connected to a coordinator, as `trot workers` prints them (`--json` or a
//! table with what each offers, fenced workers marked with the reason), and the fences `trot
//! workers unfence` cleared.

use serde::Serialize;
use std::fmt::Write;
use trot_proto as proto;

#[derive(Debug, Serialize)]
pub struct WorkerView {
    id: String,
    name: String,
    slots: u32,
    busy: u32,
    version: String,
    evaluations: u64,
    last_heard_s: f64,
    silent: bool,
    fenced: bool,
    /// Why it is fenced (empty if it is not).
    fence_reason: String,
    fingerprint: String,
    /// A rapier worker of another build than the coordinator's: it serves only runs pinned to
    /// its fingerprint.
    fingerprint_mismatch: bool,
    /// What it offers (`simulator=rapier`, ...).
    capabilities: Vec<String>,
}

impl From<&proto::WorkerInfo> for WorkerView {
    fn from(worker: &proto::WorkerInfo) -> WorkerView {
        WorkerView {
            id: worker.id.clone(),
            name: worker.name.clone(),
            slots: worker.slots,
            busy: worker.busy,
            version: worker.version.clone(),
            evaluations: worker.evaluations,
            last_heard_s: worker.last_heard_s,
            silent: worker.silent,
            fenced: worker.fenced,
            fence_reason: worker.fence_reason.clone(),
            fingerprint: worker.fingerprint.clone(),
            fingerprint_mismatch: worker.fingerprint_mismatch,
            capabilities: worker.capabilities.clone(),
        }
    }
}

/// Workers as a table: one line each, ending with what it offers; a rapier worker of another
/// build than the coordinator's has its fingerprint marked.
pub fn table(workers: &[proto::WorkerInfo]) -> Result<String, std::fmt::Error> {
    let mut out = String::from(
        "id                   name                 slots busy evaluations  fingerprint        last heard  capabilities\n",
    );
    for w in workers {
        let heard = format!(
            "{:.1} s ago{}",
            w.last_heard_s,
            if w.silent { " (silent)" } else { "" }
        );
        writeln!(
            out,
            "{:<20} {:<20} {:>5} {:>4} {:>11}  {:<16} {} {:<11} {}",
            w.id,
            w.name,
            w.slots,
            w.busy,
            w.evaluations,
            w.fingerprint,
            if w.fingerprint_mismatch { '*' } else { ' ' },
            heard,
            w.capabilities.join(", ")
        )?;
        if w.fenced {
            writeln!(out, "{:<20} fenced: {}", "", w.fence_reason)?;
        }
    }
    if workers.iter().any(|w| w.fingerprint_mismatch) {
        out.push_str(
            "* another build than the coordinator's: it serves only runs pinned to its fingerprint\n",
        );
    }
    Ok(out)
}

/// The fences cleared, one line each.
pub fn cleared(
    cleared: &[proto::clear_fences_response::Cleared],
) -> Result<String, std::fmt::Error> {
    let mut out = String::new();
    if cleared.is_empty() {
        writeln!(out, "no worker was fenced")?;
    }
    for c in cleared {
        writeln!(
            out,
            "cleared the fence on {} (fingerprint {}), fenced as it {}",
            c.name, c.fingerprint, c.reason
        )?;
    }
    Ok(out)
}

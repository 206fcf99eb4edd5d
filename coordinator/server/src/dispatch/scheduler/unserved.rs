//! Why a run's tasks wait or were given up, in words an operator can act on.

use super::task::Fault;
use std::collections::BTreeMap;
use trot_proto::capabilities::Capabilities;

/// Why a run's queued tasks wait with no connected worker that may take them, the most
/// useful reason first.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Unserved {
    #[error("no worker is connected")]
    NoWorker,
    /// No speaking worker offers every capability the run requires.
    #[error("no connected worker offers {lacking}; connected workers offer: {offered}")]
    NoCapability {
        /// The requirements no worker offers (or, if each is offered by some, all of them
        /// "together").
        lacking: String,
        /// Each set of capabilities the speaking workers offer, with how many offer it.
        offered: String,
    },
    #[error(
        "no connected worker has the run's fingerprint {fingerprint}: {others} of other builds \
         that offer what it requires are connected (`trot workers` shows their fingerprints)"
    )]
    NoMatch { fingerprint: String, others: usize },
    #[error(
        "every connected worker of the run's fingerprint is fenced ({fenced}; `trot workers \
         unfence` clears them)"
    )]
    Fenced { fenced: usize },
    #[error(
        "a task failed on every connected worker that may take it ({failed} of them): it waits \
         for another worker, and fails once {give_up} different workers have failed it or \
         {wait_s} s after its first failure"
    )]
    FailedOnEvery {
        failed: usize,
        give_up: usize,
        wait_s: u64,
    },
    #[error(
        "a task needs another worker ({replicas} different ones must answer each candidate): of \
         the {serving} connected workers of the run's fingerprint, {fenced} are fenced and the \
         others already answered it or hold it"
    )]
    Answered {
        replicas: usize,
        serving: usize,
        fenced: usize,
    },
}

/// What no connected worker offers of `requires`, the sets `offered` being what they do: the
/// requirements none offers, or, if each is offered by some, all of them together.
pub(super) fn lacking(requires: &Capabilities, offered: &[&Capabilities]) -> String {
    let nowhere: Vec<&str> = requires
        .iter()
        .filter(|r| !offered.iter().any(|o| o.contains(r)))
        .collect();
    if nowhere.is_empty() {
        format!("{requires} together")
    } else {
        nowhere.join(", ")
    }
}

/// Each set of capabilities in `offered`, with how many offer it: "simulator=rapier (2);
/// simulator=pybullet, gpu=none (1)".
pub(super) fn offers(offered: &[&Capabilities]) -> String {
    let mut counts: BTreeMap<&Capabilities, usize> = BTreeMap::new();
    for set in offered {
        *counts.entry(*set).or_default() += 1;
    }
    let listed: Vec<String> = counts
        .iter()
        .map(|(set, count)| format!("{set} ({count})"))
        .collect();
    listed.join("; ")
}

/// Why a task was given up: how often it failed, on how many workers, and what each said.
pub(super) fn given_up_message(faults: &[Fault]) -> String {
    let workers: std::collections::BTreeSet<u64> = faults.iter().map(|f| f.worker).collect();
    let messages: Vec<&str> = faults.iter().map(|f| f.message.as_str()).collect();
    format!(
        "failed {} times on {} workers: {}",
        faults.len(),
        workers.len(),
        messages.join("; ")
    )
}

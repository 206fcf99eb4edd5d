//! `trot store backup` and `trot store restore`: a data folder copied to another folder and
//! back (trot_coordinator::storage::store::backup), for batch jobs whose live store sits on a node's
//! local disk and whose copy waits on shared storage for the next job (deploy/slurm).

use crate::cli::StoreCommand;
use crate::exit::InvalidInput;
use std::path::Path;
use std::time::Instant;
use trot_coordinator::storage::store::backup::{self, BackupError, Copied};

pub fn run(command: &StoreCommand) -> anyhow::Result<()> {
    let started = Instant::now();
    let (verb, from, to, copied) = match command {
        StoreCommand::Backup { data, to } => ("backed up", data, to, backup::back_up(data, to)),
        StoreCommand::Restore { from, data } => {
            ("restored", from, data, backup::restore(from, data))
        }
    };
    let copied = copied.map_err(refusal)?;
    for name in &copied.damaged {
        eprintln!(
            "warning: left out the missing or damaged bundle {name}: its runs fail when resumed"
        );
    }
    for run in &copied.dropped {
        eprintln!(
            "note: left out run {run}: deleted from {} while it was copied",
            from.display()
        );
    }
    crate::commands::print(&summary(verb, from, to, &copied, started))
}

/// What the user gave that cannot be copied is invalid input; the rest failed while copying.
fn refusal(error: BackupError) -> anyhow::Error {
    match error {
        BackupError::NoStore { .. }
        | BackupError::HasStore { .. }
        | BackupError::NotAStore { .. }
        | BackupError::Folder(_) => InvalidInput(error.to_string()).into(),
        other => other.into(),
    }
}

fn summary(verb: &str, from: &Path, to: &Path, copied: &Copied, started: Instant) -> String {
    format!(
        "{verb} {} to {}: {} runs, {} bundles, in {:.3} s\n",
        from.display(),
        to.display(),
        copied.runs,
        copied.bundles,
        started.elapsed().as_secs_f64()
    )
}

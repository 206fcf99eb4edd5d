//! A run's rounds wherever they are: in its status while it is unfinished, in the store once
//! it has ended (a finished run's status holds its summary only: [`crate::runs::handle`]). Every round
//! is committed to the store before it shows in the status, so a run that has ended finds all
//! of them there.

use crate::runs::handle::{RunHandle, summary};
use crate::storage::store::{Store, StoreError};
use trot_proto::states::is_finished;
use trot_proto::{RoundRecord, Run};

/// The run's summary now and its rounds from round `from` on, read at the same moment.
pub fn since(
    run: &RunHandle,
    store: &Store,
    from: u32,
) -> Result<(Run, Vec<RoundRecord>), StoreError> {
    let (summary, held) = run.peek(|status| {
        let held = (!is_finished(status)).then(|| {
            let first = status.rounds.partition_point(|r| r.round < from);
            status.rounds[first..].to_vec()
        });
        (summary(status), held)
    });
    let rounds = match held {
        Some(rounds) => rounds,
        None => store.load_rounds(&run.id, from)?,
    };
    Ok((summary, rounds))
}

/// The run whole, as GetRun answers: its status with every round.
pub fn whole(run: &RunHandle, store: &Store) -> Result<Run, StoreError> {
    let (mut status, rounds) = since(run, store, 0)?;
    status.rounds = rounds;
    Ok(status)
}

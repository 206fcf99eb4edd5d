//! What a WatchRun stream sends: the run whole at first, then only what changed (its summary
//! and the rounds committed since the last message), and nothing while nothing changes. So a
//! watch of a run of R rounds carries each round once, and its bytes grow with R instead of
//! with R squared as when the whole run was resent every round. [`watch`] is that stream, as
//! gRPC's WatchRun and the dashboard's event stream both send it.

use crate::runs::handle::RunHandle;
use crate::runs::history;
use crate::storage::store::{Store, StoreError};
use std::sync::Arc;
use tokio::sync::mpsc;
use trot_proto::states::is_finished;
use trot_proto::{RoundRecord, Run, RunUpdate};

/// The updates of `run`, from its whole status to its end (or to an error reading its rounds
/// from the store, the last item), as a channel that closes then; the task sending them ends
/// when the reader drops the receiver.
pub fn watch(
    run: Arc<RunHandle>,
    store: Arc<Store>,
) -> mpsc::Receiver<Result<RunUpdate, StoreError>> {
    let mut status = run.subscribe();
    let (events, stream) = mpsc::channel(16);
    tokio::spawn(async move {
        let mut updates = RunUpdates::default();
        loop {
            status.borrow_and_update();
            let (summary, rounds) = match history::since(&run, &store, updates.next_round()) {
                Ok(read) => read,
                Err(error) => {
                    events.send(Err(error)).await.ok();
                    return;
                }
            };
            let finished = is_finished(&summary);
            if let Some(update) = updates.update(summary, rounds)
                && events.send(Ok(update)).await.is_err()
            {
                return;
            }
            if finished || status.changed().await.is_err() {
                return;
            }
        }
    });
    stream
}

/// What one watcher has been sent so far.
#[derive(Default)]
pub struct RunUpdates {
    /// The summary last sent; None before the first message.
    sent: Option<Run>,
    /// The round the next message starts from.
    next_round: u32,
}

impl RunUpdates {
    /// The round a watcher needs rounds from for its next message.
    pub fn next_round(&self) -> u32 {
        self.next_round
    }

    /// The message that brings the watcher to `summary` with `rounds` (those from
    /// [`RunUpdates::next_round`] on), or None if it already shows exactly that. The first
    /// message is always sent.
    pub fn update(&mut self, summary: Run, rounds: Vec<RoundRecord>) -> Option<RunUpdate> {
        if rounds.is_empty() && self.sent.as_ref() == Some(&summary) {
            return None;
        }
        if let Some(last) = rounds.last() {
            self.next_round = last.round + 1;
        }
        self.sent = Some(summary.clone());
        Some(RunUpdate {
            run: Some(summary),
            rounds,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round(round: u32) -> RoundRecord {
        RoundRecord {
            round,
            ..Default::default()
        }
    }

    #[test]
    fn each_round_is_sent_once_and_an_unchanged_run_not_at_all() {
        let mut updates = RunUpdates::default();
        let run = |round| Run {
            id: "r".into(),
            round,
            ..Default::default()
        };
        // The first message, even of a run without rounds.
        let first = updates.update(run(0), Vec::new()).expect("a first message");
        assert_eq!(first.run, Some(run(0)));
        assert!(updates.update(run(0), Vec::new()).is_none());
        let second = updates.update(run(1), vec![round(0), round(1)]).unwrap();
        assert_eq!(second.rounds, [round(0), round(1)]);
        assert_eq!(updates.next_round(), 2);
        assert!(updates.update(run(1), Vec::new()).is_none());
        // A changed summary without new rounds (waiting for workers, the end).
        let waiting = Run {
            waiting_for_workers: true,
            ..run(1)
        };
        let third = updates.update(waiting, Vec::new()).unwrap();
        assert!(third.rounds.is_empty());
        assert_eq!(updates.next_round(), 2);
    }
}

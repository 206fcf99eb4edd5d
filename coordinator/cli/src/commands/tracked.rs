//! A run or a study, as the client commands handle either by its id: [`Tracked`] holds what
//! differs between the two (their calls to the coordinator, their words, their progress, how
//! a watch's messages add up to a status), and [`cancel`] does the same to both. Following one
//! (`watch`) is [`super::follow`]'s, which builds on this module.

use super::client::{Client, connect};
use crate::cli::CoordinatorUrl;
use crate::views::run::waiting_note;
use tonic::{Status, Streaming};
use trot_proto::states::has_ended;
use trot_proto::states::state_name;
use trot_proto::{self as proto, RunState};

/// A progress bar's position out of its length, and the words beside it.
pub struct Progress {
    pub position: u64,
    pub length: u64,
    pub message: String,
}

/// A run or a study.
pub trait Tracked: Sized {
    /// What the commands call it ("run", "study").
    const NOUN: &'static str;
    /// The progress bar's template (indicatif's) while it is followed.
    const BAR: &'static str;
    /// One message of its watch.
    type Update;

    /// Opens the coordinator's stream of its updates, the first giving the current status.
    async fn watch(client: &mut Client, id: &str) -> Result<Streaming<Self::Update>, Status>;

    /// The status after `update`, given the one the stream's earlier messages made (None for
    /// its first message).
    fn apply(before: Option<Self>, update: Self::Update) -> Self;

    /// Cancels what of it is unfinished; returns its status once that has stopped.
    async fn cancel(client: &mut Client, id: &str) -> Result<Self, Status>;

    fn state(&self) -> RunState;

    /// Where the progress bar stands for this status.
    fn progress(&self) -> Progress;

    /// Nothing more will happen to it.
    fn has_ended(&self) -> bool {
        has_ended(self.state())
    }
}

impl Tracked for proto::Run {
    const NOUN: &'static str = "run";
    const BAR: &'static str = "{spinner} round {pos}/{len} [{bar:30}] {elapsed_precise} {msg}";
    type Update = proto::RunUpdate;

    async fn watch(client: &mut Client, id: &str) -> Result<Streaming<Self::Update>, Status> {
        let request = proto::GetRunRequest { id: id.to_string() };
        Ok(client.watch_run(request).await?.into_inner())
    }

    /// The update's summary, with the rounds so far and the update's new ones.
    fn apply(before: Option<Self>, update: Self::Update) -> Self {
        let mut rounds = before.map(|run| run.rounds).unwrap_or_default();
        rounds.extend(update.rounds);
        proto::Run {
            rounds,
            ..update.run.unwrap_or_default()
        }
    }

    async fn cancel(client: &mut Client, id: &str) -> Result<Self, Status> {
        let request = proto::GetRunRequest { id: id.to_string() };
        Ok(client.cancel_run(request).await?.into_inner())
    }

    fn state(&self) -> RunState {
        proto::Run::state(self)
    }

    fn progress(&self) -> Progress {
        let best = if self.best_fitness.is_finite() {
            format!("best {:.4} m", self.best_fitness)
        } else {
            String::new()
        };
        Progress {
            position: u64::from(self.round),
            length: u64::from(self.total_rounds),
            message: format!(
                "{best}{}",
                waiting_note(self.waiting_for_workers, &self.waiting_reason)
            ),
        }
    }
}

impl Tracked for proto::Study {
    const NOUN: &'static str = "study";
    const BAR: &'static str =
        "{spinner} {pos}/{len} evaluations [{bar:30}] {elapsed_precise} (eta {eta}) {msg}";

    type Update = proto::Study;

    async fn watch(client: &mut Client, id: &str) -> Result<Streaming<Self::Update>, Status> {
        let request = proto::GetStudyRequest { id: id.to_string() };
        Ok(client.watch_study(request).await?.into_inner())
    }

    /// Each message is the whole study.
    fn apply(_before: Option<Self>, update: Self::Update) -> Self {
        update
    }

    async fn cancel(client: &mut Client, id: &str) -> Result<Self, Status> {
        let request = proto::GetStudyRequest { id: id.to_string() };
        Ok(client.cancel_study(request).await?.into_inner())
    }

    fn state(&self) -> RunState {
        proto::Study::state(self)
    }

    fn progress(&self) -> Progress {
        let ended = self.runs.iter().filter(|r| has_ended(r.state())).count();
        Progress {
            position: self.evaluations_done,
            length: self.evaluations_total,
            message: format!(
                "{ended}/{} runs done{}",
                self.runs.len(),
                waiting_note(self.waiting_for_workers, "")
            ),
        }
    }
}

/// `trot run cancel` and `trot study cancel`: cancels `id`, then prints it with the state it
/// ended in.
pub async fn cancel<T: Tracked>(coordinator: &CoordinatorUrl, id: &str) -> anyhow::Result<()> {
    let cancelled = T::cancel(&mut connect(coordinator).await?, id).await?;
    super::print(&format!("{id} {}\n", state_name(cancelled.state())))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round(round: u32) -> proto::RoundRecord {
        proto::RoundRecord {
            round,
            ..Default::default()
        }
    }

    fn update(round: u32, rounds: Vec<proto::RoundRecord>) -> proto::RunUpdate {
        proto::RunUpdate {
            run: Some(proto::Run {
                id: "r".into(),
                round,
                ..Default::default()
            }),
            rounds,
        }
    }

    #[test]
    fn a_run_s_updates_add_up_to_the_whole_run_and_a_first_message_starts_afresh() {
        let run = proto::Run::apply(None, update(1, vec![round(0), round(1)]));
        let run = proto::Run::apply(Some(run), update(1, Vec::new()));
        let run = proto::Run::apply(Some(run), update(3, vec![round(2), round(3)]));
        assert_eq!(run.round, 3);
        assert_eq!(run.rounds, (0..4).map(round).collect::<Vec<_>>());
        // A stream opened again sends the whole run first: what came before is not kept.
        let again = proto::Run::apply(None, update(3, (0..4).map(round).collect()));
        assert_eq!(again, run);
    }
}

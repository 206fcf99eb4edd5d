//! A run or a study, as the client commands handle either by its id: [`Tracked`] holds what
//! differs between the two (their calls to the coordinator, their words, their progress), and
//! [`watch`] and [`cancel`] do the same to both. Following is [`super::follow`]'s.

use super::client::{Client, connect};
use super::follow::{Progress, follow};
use crate::cli::CoordinatorUrl;
use crate::views::run::{state_name, waiting_note};
use tonic::{Status, Streaming};
use trot_coordinator::run::has_ended;
use trot_proto::{self as proto, RunState};

/// A run or a study.
pub trait Tracked: Sized {
    /// What the commands call it ("run", "study").
    const NOUN: &'static str;
    /// The progress bar's template (indicatif's) while it is followed.
    const BAR: &'static str;

    /// Opens the coordinator's stream of its statuses, the first being the current one.
    async fn watch(client: &mut Client, id: &str) -> Result<Streaming<Self>, Status>;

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

    async fn watch(client: &mut Client, id: &str) -> Result<Streaming<Self>, Status> {
        let request = proto::GetRunRequest { id: id.to_string() };
        Ok(client.watch_run(request).await?.into_inner())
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

    async fn watch(client: &mut Client, id: &str) -> Result<Streaming<Self>, Status> {
        let request = proto::GetStudyRequest { id: id.to_string() };
        Ok(client.watch_study(request).await?.into_inner())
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

/// Dials the coordinator and follows `id` with a progress bar until it has ended, through
/// restarts of the coordinator; returns its final status.
pub async fn watch<T: Tracked>(coordinator: &CoordinatorUrl, id: &str) -> anyhow::Result<T> {
    follow(&mut connect(coordinator).await?, id).await
}

/// `trot run cancel` and `trot study cancel`: cancels `id`, then prints it with the state it
/// ended in.
pub async fn cancel<T: Tracked>(coordinator: &CoordinatorUrl, id: &str) -> anyhow::Result<()> {
    let cancelled = T::cancel(&mut connect(coordinator).await?, id).await?;
    super::print(&format!("{id} {}\n", state_name(cancelled.state())))
}

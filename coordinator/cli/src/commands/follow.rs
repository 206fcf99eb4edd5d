//! Following a run or a study to its end with a progress bar, through restarts of its
//! coordinator: `trot run watch`, `trot study watch` and the commands that wait for what they
//! created. A coordinator restarted on its data folder resumes what it held, so a lost
//! stream is opened again, for up to `RECONNECT_PATIENCE`, instead of ending the command.

use super::client::{Client, connect};
use super::tracked::Tracked;
use crate::cli::CoordinatorUrl;
use indicatif::{ProgressBar, ProgressStyle};
use std::time::{Duration, Instant};
use tonic::{Code, Status};

/// How long `follow` keeps calling a coordinator that went away, and how often.
const RECONNECT_PATIENCE: Duration = Duration::from_secs(120);
const RECONNECT_PAUSE: Duration = Duration::from_millis(500);

/// Dials the coordinator and follows `id` with a progress bar until it has ended, through
/// restarts of the coordinator; returns its final status.
pub async fn watch<T: Tracked>(coordinator: &CoordinatorUrl, id: &str) -> anyhow::Result<T> {
    follow(&mut connect(coordinator).await?, id).await
}

/// Follows `id` with a progress bar until it has ended, through restarts of its coordinator;
/// returns its final status.
pub async fn follow<T: Tracked>(client: &mut Client, id: &str) -> anyhow::Result<T> {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(T::BAR)
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let outcome = follow_with(client, id, &bar).await;
    bar.finish_and_clear();
    outcome
}

async fn follow_with<T: Tracked>(
    client: &mut Client,
    id: &str,
    bar: &ProgressBar,
) -> anyhow::Result<T> {
    let noun = T::NOUN;
    let mut last: Option<T> = None;
    let mut lost_since: Option<Instant> = None;
    loop {
        let outcome = show_until_lost(client, id, bar, &mut last, &mut lost_since).await;
        if let Some(status) = last.take_if(|status| status.has_ended()) {
            return Ok(status);
        }
        let lost = match outcome {
            Ok(()) => Status::unavailable(format!("the {noun}'s stream ended before the {noun}")),
            Err(status) if is_outage(&status) => status,
            Err(status) => return Err(status.into()),
        };
        tracing::info!("lost the coordinator while following {noun} {id}: {lost}");
        let since = *lost_since.get_or_insert_with(Instant::now);
        if since.elapsed() > RECONNECT_PATIENCE {
            anyhow::bail!(
                "lost the coordinator for {} s while following {noun} {id} ({}); it keeps \
                 running there: `trot {noun} watch {id}` once it is back",
                RECONNECT_PATIENCE.as_secs(),
                lost.message()
            );
        }
        bar.set_message("coordinator unreachable, retrying");
        tokio::time::sleep(RECONNECT_PAUSE).await;
    }
}

/// Shows the statuses of one stream until it ends (Ok) or breaks (the status). Its first
/// message gives the whole status (also after a reconnection), each later one what changed.
async fn show_until_lost<T: Tracked>(
    client: &mut Client,
    id: &str,
    bar: &ProgressBar,
    last: &mut Option<T>,
    lost_since: &mut Option<Instant>,
) -> Result<(), Status> {
    let mut updates = T::watch(client, id).await?;
    tracing::info!("following {} {id}", T::NOUN);
    let mut first = true;
    while let Some(update) = updates.message().await? {
        *lost_since = None;
        let before = if first { None } else { last.take() };
        first = false;
        let status = T::apply(before, update);
        let progress = status.progress();
        bar.set_length(progress.length);
        bar.set_position(progress.position);
        bar.set_message(progress.message);
        *last = Some(status);
    }
    Ok(())
}

/// A status that means the coordinator is away (stopped, restarting, unreachable), not that
/// the call was wrong.
fn is_outage(status: &Status) -> bool {
    matches!(
        status.code(),
        Code::Unavailable | Code::Unknown | Code::Internal | Code::Cancelled | Code::Aborted
    )
}

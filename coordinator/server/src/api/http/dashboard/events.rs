//! The dashboard's live event streams (server-sent events, read by the page with fetch() and
//! a ReadableStream, since EventSource cannot send the bearer token): each sends its view
//! whole first, then again or in part whenever the coordinator's state changes, woken by the
//! runs' own watch channels, not by the page asking again.
//!
//! - [`run`]: one run's updates as gRPC's WatchRun sends them ([`crate::runs::updates::watch`]):
//!   the run with every round first, then only the rounds committed since; it ends with the
//!   run.
//! - [`study`]: a study's status and, per run, the rounds committed since the last message
//!   (its chart's points), at most every [`MIN_INTERVAL`]; it ends with the study.
//! - [`overview`]: the overview (runs, studies, workers) when a run changes, or at the latest
//!   every [`OVERVIEW_TICK`] (for new runs and the workers' heartbeats), and only if it
//!   differs from the last one sent, at most every [`MIN_INTERVAL`].

use super::views::{OverviewView, RoundView, RunRoundsView, StudyView};
use crate::coordinator::Coordinator;
use crate::runs::handle;
use crate::runs::history;
use crate::runs::updates;
use crate::storage::store::StoreError;
use crate::storage::store::StudyRecord;
use axum::response::sse::{Event, KeepAlive, KeepAliveStream, Sse};
use serde::Serialize;
use std::collections::BTreeMap;
use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;
use tokio::time::Instant;
use tokio_stream::wrappers::ReceiverStream;
use trot_proto::states::{has_ended, is_finished};

/// The shortest time between two messages of the study and overview streams.
pub const MIN_INTERVAL: Duration = Duration::from_millis(250);
/// The longest time the overview goes unread while nothing else wakes it.
pub const OVERVIEW_TICK: Duration = Duration::from_secs(1);

/// An event stream as axum serves it, with keep-alive comments so that proxies hold it open.
pub type EventStream = Sse<KeepAliveStream<ReceiverStream<Result<Event, Infallible>>>>;

fn stream(events: mpsc::Receiver<Result<Event, Infallible>>) -> EventStream {
    Sse::new(ReceiverStream::new(events)).keep_alive(KeepAlive::default())
}

/// An event named `name` carrying `data` as JSON.
fn event(name: &str, data: &impl Serialize) -> Event {
    Event::default()
        .event(name)
        .data(serde_json::to_string(data).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}")))
}

/// The last event of a stream whose store could not be read.
fn store_error(error: &StoreError) -> Event {
    Event::default()
        .event("error")
        .data(format!("the store could not read the rounds: {error}"))
}

/// `run`'s updates: events named `update`.
pub fn run(coordinator: &Coordinator, run: Arc<handle::RunHandle>) -> EventStream {
    let mut updates = updates::watch(run, coordinator.store.clone());
    let (events, receiver) = mpsc::channel(16);
    tokio::spawn(async move {
        while let Some(update) = updates.recv().await {
            let message = match &update {
                Ok(update) => {
                    let run = update.run.clone().unwrap_or_default();
                    event("update", &RunRoundsView::of(&run, &update.rounds))
                }
                Err(error) => store_error(error),
            };
            if events.send(Ok(message)).await.is_err() {
                return;
            }
        }
    });
    stream(receiver)
}

/// A study's message: its status, and each run's rounds since the last message.
#[derive(Serialize)]
struct StudyUpdate {
    study: StudyView,
    rounds: BTreeMap<String, Vec<RoundView>>,
}

/// `record`'s updates: events named `update`.
pub fn study(coordinator: &Arc<Coordinator>, record: Arc<StudyRecord>) -> EventStream {
    let handles: Vec<_> = record
        .runs
        .iter()
        .filter_map(|member| coordinator.runs.get(&member.run_id))
        .collect();
    let mut changes = handle::changes(handles.clone());
    let coordinator = coordinator.clone();
    let (events, receiver) = mpsc::channel(16);
    tokio::spawn(async move {
        let mut next_rounds = vec![0u32; handles.len()];
        let mut last = false;
        loop {
            let sent_at = Instant::now();
            let mut rounds = BTreeMap::new();
            for (handle, next) in handles.iter().zip(&mut next_rounds) {
                let candidates = handle.peek(|r| r.spec.as_ref().map_or(1, |s| s.candidates));
                match history::since(handle, &coordinator.store, *next) {
                    Ok((_, new)) => {
                        if let Some(latest) = new.last() {
                            *next = latest.round + 1;
                        }
                        let new = new.iter().map(|r| RoundView::of(r, candidates)).collect();
                        rounds.insert(handle.id.clone(), new);
                    }
                    Err(error) => {
                        events.send(Ok(store_error(&error))).await.ok();
                        return;
                    }
                }
            }
            let study = StudyView::of(&record, &coordinator.runs);
            let ended = has_ended(record.status(&coordinator.runs).state());
            let update = StudyUpdate { study, rounds };
            if events.send(Ok(event("update", &update))).await.is_err() || ended || last {
                return;
            }
            // None: every run has ended; one last message, then the end.
            last = changes.recv().await.is_none();
            tokio::time::sleep_until(sent_at + MIN_INTERVAL).await;
        }
    });
    stream(receiver)
}

/// The overview's updates: events named `overview`.
pub fn overview(coordinator: &Arc<Coordinator>) -> EventStream {
    let coordinator = coordinator.clone();
    let (events, receiver) = mpsc::channel(4);
    tokio::spawn(async move {
        let mut sent: Option<OverviewView> = None;
        loop {
            let now = OverviewView::of(&coordinator);
            let sent_at = Instant::now();
            if sent.as_ref() != Some(&now) {
                if events.send(Ok(event("overview", &now))).await.is_err() {
                    return;
                }
                sent = Some(now);
            }
            let unfinished = coordinator
                .runs
                .list()
                .into_iter()
                .filter(|r| !r.peek(is_finished))
                .collect();
            let mut changes = handle::changes(unfinished);
            tokio::select! {
                Some(()) = changes.recv() => {}
                () = tokio::time::sleep(OVERVIEW_TICK) => {}
                () = events.closed() => return,
            }
            tokio::time::sleep_until(sent_at + MIN_INTERVAL).await;
        }
    });
    stream(receiver)
}

//! The live dashboard on the HTTP port: a page of plain HTML, CSS and JavaScript compiled
//! into the binary (no build step, no network: it works offline), and the JSON API and event
//! streams it reads.
//!
//! Access: the page and its assets ([`pages`]) are public, so that a browser can load them and
//! ask for the client token once (kept in the tab's sessionStorage); everything that reads or
//! changes the coordinator ([`api`]) sits behind the client token like the rest of the HTTP
//! port. The page is read-only unless the coordinator has a client token: the cancel endpoint
//! is a POST behind it, and a coordinator without one refuses it (403), since then anyone who
//! reaches the port could cancel runs; `trot run cancel` still works there.
//!
//! - [`views`]: the JSON the API answers.
//! - [`events`]: the live streams (server-sent events) of a run, a study and the overview.
//! - [`replay`]: the best gait of a run, recorded by the coordinator and replayed by the page.

pub mod events;
pub mod replay;
pub mod views;

use crate::coordinator::Coordinator;
use crate::runs::handle::RunHandle;
use crate::runs::history;
use crate::storage::store::StoreError;
use axum::Router;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Json, Response};
use axum::routing::{get, post};
use replay::{ReplayError, Replays};
use serde::Serialize;
use std::sync::Arc;
use views::{OverviewView, RunRoundsView, RunView, StudyView};

/// The page and its assets, as compiled in.
const INDEX_HTML: &str = include_str!("dashboard/assets/index.html");
const APP_JS: &str = include_str!("dashboard/assets/app.js");
const STYLE_CSS: &str = include_str!("dashboard/assets/style.css");

/// The public part: the page and its assets.
pub fn pages() -> Router {
    let asset = |kind: &'static str, body: &'static str| {
        get(move || async move { ([(header::CONTENT_TYPE, kind)], body) })
    };
    Router::new()
        .route("/", asset("text/html; charset=utf-8", INDEX_HTML))
        .route(
            "/dashboard/app.js",
            asset("text/javascript; charset=utf-8", APP_JS),
        )
        .route(
            "/dashboard/style.css",
            asset("text/css; charset=utf-8", STYLE_CSS),
        )
}

#[derive(Clone)]
struct Api {
    coordinator: Arc<Coordinator>,
    replays: Arc<Replays>,
    /// No client token: nothing may be changed from the page.
    read_only: bool,
}

/// The data part, to be mounted behind the client token: `read_only` when the coordinator has
/// no client token.
pub fn api(coordinator: Arc<Coordinator>, read_only: bool) -> Router {
    Router::new()
        .route("/api/session", get(session))
        .route("/api/overview", get(overview))
        .route("/api/events", get(overview_events))
        .route("/api/runs/{id}", get(run))
        .route("/api/runs/{id}/events", get(run_events))
        .route("/api/runs/{id}/replay", get(replay))
        .route("/api/runs/{id}/cancel", post(cancel))
        .route("/api/studies/{id}", get(study))
        .route("/api/studies/{id}/events", get(study_events))
        .with_state(Api {
            coordinator,
            replays: Arc::new(Replays::default()),
            read_only,
        })
}

/// What the API refuses or fails at; its HTTP status is chosen here, at the edge.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    #[error("no run with id '{0}'")]
    UnknownRun(String),
    #[error("no study with id '{0}'")]
    UnknownStudy(String),
    #[error(
        "this dashboard is read-only: the coordinator has no client token \
         (--client-token-file), so runs cannot be cancelled from the page; use `trot run cancel`"
    )]
    ReadOnly,
    #[error("the store could not read the run's rounds: {0}")]
    Store(#[from] StoreError),
    #[error("{0}")]
    Replay(#[from] ReplayError),
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = match &self {
            ApiError::UnknownRun(_) | ApiError::UnknownStudy(_) => StatusCode::NOT_FOUND,
            ApiError::ReadOnly => StatusCode::FORBIDDEN,
            ApiError::Store(_) | ApiError::Replay(_) => StatusCode::INTERNAL_SERVER_ERROR,
        };
        (
            status,
            Json(serde_json::json!({ "error": self.to_string() })),
        )
            .into_response()
    }
}

impl Api {
    fn run(&self, id: &str) -> Result<Arc<RunHandle>, ApiError> {
        self.coordinator
            .runs
            .get(id)
            .ok_or_else(|| ApiError::UnknownRun(id.to_string()))
    }

    fn study(&self, id: &str) -> Result<Arc<crate::storage::store::StudyRecord>, ApiError> {
        self.coordinator
            .studies
            .get(id)
            .ok_or_else(|| ApiError::UnknownStudy(id.to_string()))
    }
}

#[derive(Serialize)]
struct Session {
    read_only: bool,
    fingerprint: String,
}

/// What the page needs to know first (and, asked with a token, whether the token is right).
async fn session(State(api): State<Api>) -> Json<Session> {
    Json(Session {
        read_only: api.read_only,
        fingerprint: api.coordinator.fingerprint.to_string(),
    })
}

async fn overview(State(api): State<Api>) -> Json<OverviewView> {
    Json(OverviewView::of(&api.coordinator))
}

async fn overview_events(State(api): State<Api>) -> events::EventStream {
    events::overview(&api.coordinator)
}

/// A run whole: its summary and every round.
async fn run(
    State(api): State<Api>,
    Path(id): Path<String>,
) -> Result<Json<RunRoundsView>, ApiError> {
    let run = history::whole(&*api.run(&id)?, &api.coordinator.store)?;
    Ok(Json(RunRoundsView::of(&run, &run.rounds)))
}

async fn run_events(
    State(api): State<Api>,
    Path(id): Path<String>,
) -> Result<events::EventStream, ApiError> {
    Ok(events::run(&api.coordinator, api.run(&id)?))
}

async fn replay(State(api): State<Api>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let run = history::whole(&*api.run(&id)?, &api.coordinator.store)?;
    let json = api.replays.of(&api.coordinator, &run).await?;
    Ok((
        [(header::CONTENT_TYPE, "application/json")],
        json.to_string(),
    )
        .into_response())
}

/// Cancels a run (only with the client token) and answers once it has ended.
async fn cancel(State(api): State<Api>, Path(id): Path<String>) -> Result<Json<RunView>, ApiError> {
    if api.read_only {
        return Err(ApiError::ReadOnly);
    }
    let run = api.run(&id)?;
    if run.cancel() {
        run.ended().await;
        tracing::info!(run = %run.id, "run cancelled from the dashboard");
    }
    Ok(Json(run.peek(|r| RunView::from(r))))
}

async fn study(
    State(api): State<Api>,
    Path(id): Path<String>,
) -> Result<Json<StudyView>, ApiError> {
    Ok(Json(StudyView::of(
        &*api.study(&id)?,
        &api.coordinator.runs,
    )))
}

async fn study_events(
    State(api): State<Api>,
    Path(id): Path<String>,
) -> Result<events::EventStream, ApiError> {
    Ok(events::study(&api.coordinator, api.study(&id)?))
}

//! `/metrics`: a registry's current values in the OpenMetrics text format, as Prometheus
//! scrapes them. The coordinator serves its own ([`crate::metrics`]) behind the client token;
//! a worker serves its own with the same route, in plain text (`trot worker --metrics-listen`).

use axum::Router;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use prometheus_client::registry::Registry;
use std::sync::Arc;

/// The content type of the OpenMetrics text format.
pub const CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

/// A router serving `metrics` at `GET /metrics`.
pub fn router<M: AsRef<Registry> + Send + Sync + 'static>(metrics: Arc<M>) -> Router {
    Router::new().route("/metrics", get(move || scrape(metrics)))
}

async fn scrape<M: AsRef<Registry>>(metrics: Arc<M>) -> Response {
    let mut body = String::new();
    match prometheus_client::encoding::text::encode(&mut body, (*metrics).as_ref()) {
        Ok(()) => ([(header::CONTENT_TYPE, CONTENT_TYPE)], body).into_response(),
        Err(std::fmt::Error) => (
            StatusCode::INTERNAL_SERVER_ERROR,
            "the metrics could not be written",
        )
            .into_response(),
    }
}

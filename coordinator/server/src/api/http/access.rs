//! The HTTP port's one access rule: with a client token, every request presents it as
//! `Authorization: Bearer TOKEN` (as Prometheus' `authorization` setting sends it), or it is
//! answered 401 and nothing is read or changed.

use axum::extract::{Request, State};
use axum::http::{StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::sync::Arc;
use trot_proto::auth::check_bearer;

/// The client token asked of every request, if any.
#[derive(Clone)]
pub struct Token(pub Option<Arc<str>>);

/// Passes `request` on if it presents the token (or none is required), else answers 401.
pub async fn require_token(State(token): State<Token>, request: Request, next: Next) -> Response {
    let header = request
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok());
    match check_bearer(token.0.as_deref(), header) {
        Ok(()) => next.run(request).await,
        Err(refusal) => (
            StatusCode::UNAUTHORIZED,
            [(header::WWW_AUTHENTICATE, "Bearer")],
            refusal.to_string(),
        )
            .into_response(),
    }
}

//! Bearer tokens: one for workers, one for clients. A coordinator given a token refuses calls
//! to that service without `authorization: Bearer TOKEN` (UNAUTHENTICATED, nothing changes).
//! Tokens are read from a file or the environment, never from the command line alone, where
//! other users of the machine could read them in the process list. A presented token is
//! compared with the expected one as fixed-size digests, in constant time.

use sha2::{Digest, Sha256};
use std::path::Path;
use subtle::ConstantTimeEq;
use tonic::metadata::MetadataValue;
use tonic::service::Interceptor;
use tonic::{Request, Status};

pub const WORKER_TOKEN_ENV: &str = "TROT_WORKER_TOKEN";
pub const CLIENT_TOKEN_ENV: &str = "TROT_CLIENT_TOKEN";

/// The token from `file` if given, else from the environment variable `env`, if set.
pub fn read_token(file: Option<&Path>, env: &str) -> Result<Option<String>, String> {
    let token = match file {
        Some(file) => Some(
            std::fs::read_to_string(file)
                .map_err(|e| format!("reading the token file {}: {e}", file.display()))?,
        ),
        None => std::env::var(env).ok(),
    };
    let token = token
        .map(|t| t.trim().to_string())
        .filter(|t| !t.is_empty());
    if token
        .as_ref()
        .is_some_and(|t| !t.chars().all(|c| c.is_ascii_graphic()))
    {
        return Err("the token must be printable ASCII without spaces".into());
    }
    Ok(token)
}

/// Server side: checks the bearer token, if one is required.
#[derive(Clone)]
pub struct RequireToken(pub Option<String>);

impl Interceptor for RequireToken {
    fn call(&mut self, request: Request<()>) -> Result<Request<()>, Status> {
        let header = request
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok());
        check_bearer(self.0.as_deref(), header)
            .map(|()| request)
            .map_err(|refusal| Status::unauthenticated(refusal.to_string()))
    }
}

/// Why a call was refused its bearer token.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum TokenRefusal {
    #[error("a bearer token is required")]
    Missing,
    #[error("wrong bearer token")]
    Wrong,
}

/// Checks an `authorization` header's value (`Bearer TOKEN`) against the token `expected`, if
/// one is required: the one rule of the gRPC services and the HTTP port alike.
pub fn check_bearer(expected: Option<&str>, header: Option<&str>) -> Result<(), TokenRefusal> {
    let Some(expected) = expected else {
        return Ok(());
    };
    match header.and_then(|v| v.strip_prefix("Bearer ")) {
        Some(token) if same(token.as_bytes(), expected.as_bytes()) => Ok(()),
        Some(_) => Err(TokenRefusal::Wrong),
        None => Err(TokenRefusal::Missing),
    }
}

/// Compares the SHA-256 digests of both, in constant time: digests have one fixed size, so
/// the timing says nothing about the token, neither where a guess first differs nor how long
/// the token is.
fn same(presented: &[u8], expected: &[u8]) -> bool {
    Sha256::digest(presented)
        .ct_eq(&Sha256::digest(expected))
        .into()
}

/// Client side: presents the bearer token, if there is one.
#[derive(Clone)]
pub struct PresentToken(pub Option<String>);

impl Interceptor for PresentToken {
    fn call(&mut self, mut request: Request<()>) -> Result<Request<()>, Status> {
        if let Some(token) = &self.0 {
            let value = MetadataValue::try_from(format!("Bearer {token}"))
                .map_err(|_| Status::invalid_argument("the token is not a valid header value"))?;
            request.metadata_mut().insert("authorization", value);
        }
        Ok(request)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn call(required: Option<&str>, presented: Option<&str>) -> Result<(), tonic::Code> {
        let mut request = Request::new(());
        PresentToken(presented.map(str::to_string))
            .call(Request::new(()))
            .map(|r| request = r)
            .unwrap();
        RequireToken(required.map(str::to_string))
            .call(request)
            .map(|_| ())
            .map_err(|s| s.code())
    }

    #[test]
    fn tokens_are_checked_only_where_required() {
        assert_eq!(call(None, None), Ok(()));
        assert_eq!(call(Some("s3cret"), Some("s3cret")), Ok(()));
        assert_eq!(
            call(Some("s3cret"), Some("guess")),
            Err(tonic::Code::Unauthenticated)
        );
        assert_eq!(
            call(Some("s3cret"), None),
            Err(tonic::Code::Unauthenticated)
        );
    }

    #[test]
    fn only_the_very_token_passes_whatever_its_length() {
        for guess in [
            "",
            "s",
            "s3cre",
            "s3cret ",
            "s3cret!",
            "s3crets3cret",
            "S3CRET",
        ] {
            assert!(!same(guess.as_bytes(), b"s3cret"), "{guess:?} passed");
        }
        assert!(same(b"s3cret", b"s3cret"));
    }
}

//! Exit codes, so that scripts can tell a bad input from a failure (`trot --help` words them
//! for people: `cli::EXIT_CODES`).
//!
//! - 0: success;
//! - 1: the command failed while running (a simulation diverged, a file could not be written);
//! - 2: the command line itself is wrong (clap's usage errors);
//! - 4: the coordinator did not let the call in (UNAUTHENTICATED, PERMISSION_DENIED), is
//!   full (RESOURCE_EXHAUSTED) or refused it in the state things are in (FAILED_PRECONDITION:
//!   deleting a run that is still running, say);
//! - 3: an input was refused (a robot bundle, a gait, a setting, a run spec, an unknown run
//!   id, an output folder that exists, a coordinator URL or TLS file that cannot be used):
//!   nothing was run or changed.

use std::process::ExitCode;
use trot_report::ReportError;
use trot_worker::agent::AgentError;
use trot_worker::episode::EpisodeError;
use trot_worker::playback::PlaybackError;
use trot_worker::{BundleError, GaitError};

pub const SUCCESS: ExitCode = ExitCode::SUCCESS;
pub const FAILURE: u8 = 1;
pub const INVALID_INPUT: u8 = 3;
pub const REFUSED: u8 = 4;

/// An input the user gave that was refused, for errors not already typed by the worker crate.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InvalidInput(pub String);

pub fn code_for(error: &anyhow::Error) -> ExitCode {
    let invalid = error.chain().any(|cause| {
        cause.is::<BundleError>()
            || cause.is::<PlaybackError>()
            || cause.is::<GaitError>()
            || cause.is::<InvalidInput>()
            || matches!(
                cause.downcast_ref::<AgentError>(),
                Some(AgentError::Dial(_) | AgentError::Cache(_))
            )
            || cause
                .downcast_ref::<ReportError>()
                .is_some_and(ReportError::is_refusal)
            || cause.downcast_ref::<tonic::Status>().is_some_and(|status| {
                matches!(
                    status.code(),
                    tonic::Code::InvalidArgument | tonic::Code::NotFound
                )
            })
            || matches!(
                cause.downcast_ref::<EpisodeError>(),
                Some(
                    EpisodeError::Gait(_)
                        | EpisodeError::Setting { .. }
                        | EpisodeError::TraceArgument { .. }
                )
            )
    });
    let refused = error.chain().any(|cause| {
        cause.downcast_ref::<tonic::Status>().is_some_and(|status| {
            matches!(
                status.code(),
                tonic::Code::Unauthenticated
                    | tonic::Code::PermissionDenied
                    | tonic::Code::ResourceExhausted
                    | tonic::Code::FailedPrecondition
            )
        })
    });
    ExitCode::from(if refused {
        REFUSED
    } else if invalid {
        INVALID_INPUT
    } else {
        FAILURE
    })
}

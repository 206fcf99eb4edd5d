//! Run states as every part of trot reads them: whether a run has ended, and the one name each
//! state has for people (messages, views, the dashboard). The store's encoding on disk is the
//! proto's own enum name, and stays apart from this.

use crate::{Run, RunState};

/// Succeeded, failed or cancelled: nothing more will happen.
pub fn has_ended(state: RunState) -> bool {
    matches!(
        state,
        RunState::Succeeded | RunState::Failed | RunState::Cancelled
    )
}

/// `run` has ended ([`has_ended`]).
pub fn is_finished(run: &Run) -> bool {
    has_ended(run.state())
}

/// A state as people read it: "queued", "running", "succeeded", "failed", "cancelled", or
/// "unknown" for a state this build does not know.
pub fn state_name(state: RunState) -> &'static str {
    match state {
        RunState::Unspecified => "unknown",
        RunState::Queued => "queued",
        RunState::Running => "running",
        RunState::Succeeded => "succeeded",
        RunState::Failed => "failed",
        RunState::Cancelled => "cancelled",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_state_has_a_name_of_its_own_and_only_the_last_three_have_ended() {
        let all = [
            RunState::Unspecified,
            RunState::Queued,
            RunState::Running,
            RunState::Succeeded,
            RunState::Failed,
            RunState::Cancelled,
        ];
        let names: std::collections::BTreeSet<_> = all.iter().map(|s| state_name(*s)).collect();
        assert_eq!(names.len(), all.len());
        let ended: Vec<_> = all.into_iter().filter(|s| has_ended(*s)).collect();
        assert_eq!(
            ended,
            [RunState::Succeeded, RunState::Failed, RunState::Cancelled]
        );
    }
}

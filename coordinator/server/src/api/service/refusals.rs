//! How the coordinator's domain errors reach clients: each becomes one gRPC status, here and
//! nowhere else. A bad spec, study, bundle or ListRuns page is INVALID_ARGUMENT (clients exit
//! 3), a full coordinator RESOURCE_EXHAUSTED (exit 4), a bundle a worker asks for that was
//! never accepted NOT_FOUND, and so is clearing the fence of a worker that has none (exit 3);
//! an autoscaler's bad `slotsPerWorker` is INVALID_ARGUMENT and an unknown metric NOT_FOUND;
//! deleting an unknown run or study is NOT_FOUND, an unfinished one (or a run of a study)
//! FAILED_PRECONDITION (clients exit 4), and so is extending a run that has not succeeded or
//! is a study's (a bad count of evaluations to add is INVALID_ARGUMENT); an unknown trial is
//! NOT_FOUND, one in the wrong state (or of an ended run) FAILED_PRECONDITION, a non-finite
//! fitness or a missing reason INVALID_ARGUMENT; a backup the store could not give, INTERNAL (or
//! UNAVAILABLE while the store stays locked, to try again); the message is the error's, word
//! for word.

use crate::coordinator::BundleRefused;
use crate::coordinator::deletion::DeleteError;
use crate::coordinator::extension::ExtendError;
use crate::dispatch::fences::UnfenceError;
use crate::physical::trials::{TrialError, Unreadable};
use crate::runs::capacity::AtCapacity;
use crate::runs::demand::{KindError, TargetError, UnknownMetric};
use crate::runs::listing::PageError;
use crate::runs::study::StudyError;
use crate::spec::SpecError;
use crate::storage::bundles::Unavailable;
use crate::storage::snapshot::SnapshotError;
use crate::storage::store::backup::BackupError;
use tonic::Status;

impl From<SpecError> for Status {
    fn from(error: SpecError) -> Status {
        Status::invalid_argument(error.to_string())
    }
}

impl From<StudyError> for Status {
    fn from(error: StudyError) -> Status {
        Status::invalid_argument(error.to_string())
    }
}

impl From<AtCapacity> for Status {
    fn from(error: AtCapacity) -> Status {
        Status::resource_exhausted(error.to_string())
    }
}

impl From<BundleRefused> for Status {
    fn from(error: BundleRefused) -> Status {
        match error {
            BundleRefused::Interrupted(_) | BundleRefused::Unrecorded(_) => {
                Status::internal(error.to_string())
            }
            BundleRefused::NotHeld(_) => Status::not_found(error.to_string()),
            BundleRefused::Damaged(_) => Status::data_loss(error.to_string()),
            BundleRefused::Malformed(_)
            | BundleRefused::NotARobot(_)
            | BundleRefused::Both
            | BundleRefused::UnknownBuiltin(_)
            | BundleRefused::NoReference => Status::invalid_argument(error.to_string()),
        }
    }
}

impl From<UnfenceError> for Status {
    fn from(error: UnfenceError) -> Status {
        match error {
            UnfenceError::NotFenced(_) => Status::not_found(error.to_string()),
            UnfenceError::NoName | UnfenceError::NameAndAll(_) => {
                Status::invalid_argument(error.to_string())
            }
        }
    }
}

impl From<PageError> for Status {
    fn from(error: PageError) -> Status {
        match error {
            PageError::Size(_) | PageError::Token(_) => Status::invalid_argument(error.to_string()),
            PageError::Store(_) => Status::internal(error.to_string()),
        }
    }
}

impl From<TargetError> for Status {
    fn from(error: TargetError) -> Status {
        Status::invalid_argument(error.to_string())
    }
}

impl From<KindError> for Status {
    fn from(error: KindError) -> Status {
        Status::invalid_argument(error.to_string())
    }
}

impl From<Unavailable> for Status {
    fn from(error: Unavailable) -> Status {
        match error {
            Unavailable::Unknown(_) => Status::not_found(error.to_string()),
            Unavailable::Damaged { .. } => Status::data_loss(error.to_string()),
            Unavailable::Interrupted(_) => Status::unavailable(error.to_string()),
        }
    }
}

impl From<UnknownMetric> for Status {
    fn from(error: UnknownMetric) -> Status {
        Status::not_found(error.to_string())
    }
}

impl From<DeleteError> for Status {
    fn from(error: DeleteError) -> Status {
        match error {
            DeleteError::UnknownRun(_)
            | DeleteError::UnknownStudy(_)
            | DeleteError::UnknownBundle(_) => Status::not_found(error.to_string()),
            DeleteError::RunUnfinished { .. }
            | DeleteError::InStudy { .. }
            | DeleteError::StudyUnfinished { .. }
            | DeleteError::BundleInUse { .. } => Status::failed_precondition(error.to_string()),
            DeleteError::Store(_) => Status::internal(error.to_string()),
        }
    }
}

impl From<TrialError> for Status {
    fn from(error: TrialError) -> Status {
        match error {
            TrialError::Unknown(_) => Status::not_found(error.to_string()),
            TrialError::WrongState { .. } | TrialError::RunEnded { .. } => {
                Status::failed_precondition(error.to_string())
            }
            TrialError::NotFinite(_) | TrialError::Reason { .. } => {
                Status::invalid_argument(error.to_string())
            }
            TrialError::Resuming { .. } => Status::unavailable(error.to_string()),
            TrialError::Store { .. } => Status::internal(error.to_string()),
        }
    }
}

impl From<ExtendError> for Status {
    fn from(error: ExtendError) -> Status {
        match error {
            ExtendError::UnknownRun(_) => Status::not_found(error.to_string()),
            ExtendError::NotSucceeded { .. } | ExtendError::InStudy { .. } => {
                Status::failed_precondition(error.to_string())
            }
            ExtendError::Evaluations { .. } | ExtendError::Spec(_) => {
                Status::invalid_argument(error.to_string())
            }
            ExtendError::AtCapacity(_) => Status::resource_exhausted(error.to_string()),
            ExtendError::Bundle { .. } | ExtendError::Store(_) | ExtendError::Interrupted(_) => {
                Status::internal(error.to_string())
            }
        }
    }
}

impl From<Unreadable> for Status {
    fn from(error: Unreadable) -> Status {
        Status::internal(error.to_string())
    }
}

impl From<SnapshotError> for Status {
    fn from(error: SnapshotError) -> Status {
        match error {
            SnapshotError::Copy(BackupError::Busy { .. }) | SnapshotError::Interrupted => {
                Status::unavailable(error.to_string())
            }
            _ => Status::internal(error.to_string()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tonic::Code;

    #[test]
    fn each_refusal_keeps_its_code_and_its_message() {
        let spec = Status::from(SpecError::Candidates(0));
        assert_eq!(spec.code(), Code::InvalidArgument);
        assert_eq!(spec.message(), "candidates = 0: must be in 1..=10000");
        let study = Status::from(StudyError::EmptyName);
        assert_eq!(study.code(), Code::InvalidArgument);
        assert_eq!(study.message(), "name: empty");
        let bundle = Status::from(BundleRefused::Both);
        assert_eq!(bundle.code(), Code::InvalidArgument);
        assert_eq!(
            bundle.message(),
            "bundle and robot: both given; give the robot's files or a reference to it, not both"
        );
        let unheld = Status::from(BundleRefused::NotHeld("ab12".into()));
        assert_eq!(unheld.code(), Code::NotFound);
        assert_eq!(
            unheld.message(),
            "robot.bundle_hash: this coordinator holds no bundle with hash ab12 (upload it with \
             UploadBundle, or send its files)"
        );
        let unfenced = Status::from(UnfenceError::NotFenced("w".into()));
        assert_eq!(unfenced.code(), Code::NotFound);
        assert_eq!(unfenced.message(), "no fenced worker is named 'w'");
        assert_eq!(
            Status::from(UnfenceError::NoName).code(),
            Code::InvalidArgument
        );
        let page = Status::from(PageError::Size(1001));
        assert_eq!(page.code(), Code::InvalidArgument);
        assert_eq!(
            page.message(),
            "page_size = 1001: must be in 0..=1000 (0 means 100)"
        );
        let unknown = Status::from(Unavailable::Unknown("abc".into()));
        assert_eq!(unknown.code(), Code::NotFound);
        assert_eq!(unknown.message(), "no bundle with hash abc");
        let full = Status::from(AtCapacity {
            unfinished: 2,
            more: 1,
            max: 2,
        });
        assert_eq!(full.code(), Code::ResourceExhausted);
        assert_eq!(
            full.message(),
            "2 runs are unfinished and 1 more were asked for; this coordinator takes at most 2 \
             at once (--max-runs 2): wait for some to end or cancel them"
        );
        let target = Status::from(TargetError::Missing);
        assert_eq!(target.code(), Code::InvalidArgument);
        assert_eq!(target.message(), TargetError::Missing.to_string());
        let unknown = Status::from(DeleteError::UnknownRun("r1".into()));
        assert_eq!(unknown.code(), Code::NotFound);
        assert_eq!(unknown.message(), "no run with id 'r1'");
        let running = Status::from(DeleteError::RunUnfinished {
            id: "r1".into(),
            state: "running",
        });
        assert_eq!(running.code(), Code::FailedPrecondition);
        assert!(running.message().starts_with("run r1 is running:"));
        let member = Status::from(DeleteError::InStudy {
            run: "r1".into(),
            study: "s1".into(),
        });
        assert_eq!(member.code(), Code::FailedPrecondition);
        assert!(member.message().contains("trot study delete s1"));
        let metric = Status::from(UnknownMetric("queue".into()));
        assert_eq!(metric.code(), Code::NotFound);
        assert_eq!(
            metric.message(),
            "no metric named 'queue': this coordinator reports only trot-outstanding-candidates"
        );
    }
}

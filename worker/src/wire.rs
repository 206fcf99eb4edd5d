//! Conversions between the wire messages (`trot_proto`) and the simulator's own types.

use crate::episode::{EpisodeOutcome, EpisodeSettings};
use crate::gait::Gait;
use trot_proto as proto;

impl From<proto::Gait> for Gait {
    fn from(g: proto::Gait) -> Gait {
        Gait {
            omega: g.omega,
            amplitude: g.amplitude,
            phase: g.phase,
            offset: g.offset,
        }
    }
}

impl From<Gait> for proto::Gait {
    fn from(g: Gait) -> proto::Gait {
        proto::Gait {
            omega: g.omega,
            amplitude: g.amplitude,
            phase: g.phase,
            offset: g.offset,
        }
    }
}

impl From<proto::EpisodeSettings> for EpisodeSettings {
    fn from(s: proto::EpisodeSettings) -> EpisodeSettings {
        EpisodeSettings {
            duration: s.duration,
            settle: s.settle,
            step_hz: s.step_hz,
        }
    }
}

impl From<EpisodeSettings> for proto::EpisodeSettings {
    fn from(s: EpisodeSettings) -> proto::EpisodeSettings {
        proto::EpisodeSettings {
            duration: s.duration,
            settle: s.settle,
            step_hz: s.step_hz,
            terrain: None,
        }
    }
}

impl From<EpisodeOutcome> for proto::Outcome {
    fn from(o: EpisodeOutcome) -> proto::Outcome {
        proto::Outcome {
            fitness: o.fitness,
            lateral_drift: o.lateral_drift,
            final_height: o.final_height,
            fell: o.fell,
            tracking_rms_deg: o.tracking_rms_deg,
            tracking_max_deg: o.tracking_max_deg,
            steps: o.steps,
            wall_time_s: o.wall_time_s,
            // trot's own worker never reports an invalid trial (docs/physical.md).
            invalid: String::new(),
        }
    }
}

impl From<&crate::pack::PackedBundle> for proto::Bundle {
    fn from(b: &crate::pack::PackedBundle) -> proto::Bundle {
        proto::Bundle {
            files: b
                .files
                .iter()
                .map(|(path, content)| proto::BundleFile {
                    path: path.clone(),
                    content: content.clone(),
                })
                .collect(),
        }
    }
}

impl From<proto::Bundle> for crate::pack::PackedBundle {
    fn from(b: proto::Bundle) -> crate::pack::PackedBundle {
        let mut files: Vec<_> = b.files.into_iter().map(|f| (f.path, f.content)).collect();
        files.sort();
        crate::pack::PackedBundle { files }
    }
}

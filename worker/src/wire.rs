//! Conversions between the wire messages (`trot_proto`) and the simulator's own types. The
//! wire's episode settings carry the terrain too, so they convert to settings and terrain
//! together ([`settings_and_terrain`]): a conversion that kept the settings alone would replay a
//! rough or sloped episode on the flat plane. Checks that read the window alone say so
//! ([`window`]).

use crate::episode::{EpisodeOutcome, EpisodeSettings};
use crate::gait::Gait;
use crate::terrain::{Terrain, TerrainError};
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

/// The episode settings and the terrain of the wire's `EpisodeSettings`, which carries both: an
/// episode played from them walks the ground it was scored on. Its terrain checked as a
/// worker checks it ([`Terrain::from_proto`]).
pub fn settings_and_terrain(
    wire: &proto::EpisodeSettings,
) -> Result<(EpisodeSettings, Terrain), TerrainError> {
    Ok((window(wire), Terrain::from_proto(wire.terrain.as_ref())?))
}

/// The window of the wire's `EpisodeSettings` (its length, settling and step rate) without its
/// terrain: what a check of a spec's window or of an outcome's step count reads. An episode
/// needs its ground too: [`settings_and_terrain`].
pub fn window(wire: &proto::EpisodeSettings) -> EpisodeSettings {
    EpisodeSettings {
        duration: wire.duration,
        settle: wire.settle,
        step_hz: wire.step_hz,
    }
}

/// Settings on the flat plane (no terrain), as a spec without a terrain reads.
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

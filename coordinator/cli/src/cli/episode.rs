//! What an episode is, as every command that simulates or creates runs takes it: the robot
//! (`--robot`), the measured window and physics rate, the ground (`--terrain`) and the robust
//! conditions (`--conditions`, `--start-yaw`, `--start-offset`).

use clap::Args;
use std::path::PathBuf;
use trot_worker::bundle::BUILTIN_NAME;
use trot_worker::episode::{DEFAULT_DURATION, DEFAULT_SETTLE, DEFAULT_STEP_HZ};
use trot_worker::terrain::Terrain;

#[derive(Debug, Clone, Args)]
pub struct RobotArg {
    /// A robot bundle folder (robot.toml, a URDF, its meshes), its robot.toml, a bare URDF, or
    /// builtin:trotbot, the project's robot compiled into the binary (docs/robots.md).
    #[arg(long, default_value = BUILTIN_NAME)]
    pub robot: PathBuf,
}

#[derive(Debug, Clone, Copy, Args)]
pub struct EpisodeArgs {
    /// Length of the measured window (s).
    #[arg(long, default_value_t = DEFAULT_DURATION)]
    pub duration: f64,
    /// Settling time before the window, motors holding the gait's starting pose (s).
    #[arg(long, default_value_t = DEFAULT_SETTLE)]
    pub settle: f64,
    /// Physics steps per simulated second (Hz).
    #[arg(long, default_value_t = DEFAULT_STEP_HZ)]
    pub step_hz: f64,
}

impl EpisodeArgs {
    pub fn settings(&self) -> trot_worker::EpisodeSettings {
        trot_worker::EpisodeSettings {
            duration: self.duration,
            settle: self.settle,
            step_hz: self.step_hz,
        }
    }
}

/// The ground episodes walk on (docs/physics.md, "Terrains and robust fitness").
#[derive(Debug, Clone, Copy, Args)]
pub struct TerrainArgs {
    /// The ground: `flat` (the plane z = 0), `slope:DEG` (a plane uphill along the robot's
    /// forward axis, in [-30, 30] degrees) or `rough:M[:CELL]` (a seeded heightfield of
    /// heights in [0, M] m, M in (0, 0.2], its vertices CELL m apart, in [0.05, 1], default
    /// 0.1). A run on another terrain than flat must require simulator=rapier. `trot eval`
    /// and `trot bench` draw a rough terrain from seed 0.
    #[arg(long, value_name = "TERRAIN", default_value = "flat", value_parser = parse_terrain)]
    pub terrain: Terrain,
}

impl Default for TerrainArgs {
    /// The flat plane, as without the option.
    fn default() -> Self {
        TerrainArgs {
            terrain: Terrain::Flat,
        }
    }
}

/// A `--terrain` value, its numbers checked as the coordinator checks them.
fn parse_terrain(text: &str) -> Result<Terrain, String> {
    let number = |s: &str| {
        s.parse::<f64>()
            .map_err(|_| format!("{s:?} is not a number"))
    };
    let mut terrain = trot_proto::Terrain::default();
    match text.split(':').collect::<Vec<_>>().as_slice() {
        ["flat"] => {}
        ["slope", degrees] => {
            terrain.set_kind(trot_proto::TerrainKind::Slope);
            terrain.slope_deg = number(degrees)?;
        }
        ["rough", height] | ["rough", height, ""] => {
            terrain.set_kind(trot_proto::TerrainKind::Rough);
            terrain.roughness_m = number(height)?;
        }
        ["rough", height, cell] => {
            terrain.set_kind(trot_proto::TerrainKind::Rough);
            terrain.roughness_m = number(height)?;
            terrain.cell_m = number(cell)?;
        }
        _ => return Err("expected flat, slope:DEG or rough:M[:CELL]".into()),
    }
    Terrain::from_proto(Some(&terrain)).map_err(|e| e.to_string())
}

/// Robust fitness: each candidate evaluated under K conditions, its fitness their mean
/// (docs/physics.md, "Terrains and robust fitness").
#[derive(Debug, Clone, Copy, Args)]
pub struct RobustnessArgs {
    /// K, the episodes per candidate (1..=16), each under its own condition: a heightfield
    /// of its own on a rough terrain, and the start perturbed by --start-yaw and
    /// --start-offset. Counted as one evaluation of the budget; the same K conditions for
    /// every candidate of a round, new ones each round, drawn from the run's seed.
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub conditions: u32,
    /// Largest start yaw offset (degrees, in [0, 180]): each condition's start is turned by a
    /// yaw uniform in [-DEG, DEG].
    #[arg(long, value_name = "DEG", default_value_t = 0.0)]
    pub start_yaw: f64,
    /// Largest start position offset (m, in [0, 5]): each condition's start is moved by x and
    /// y offsets uniform in [-M, M].
    #[arg(long, value_name = "M", default_value_t = 0.0)]
    pub start_offset: f64,
}

impl Default for RobustnessArgs {
    /// One condition, the usual start: no robustness.
    fn default() -> Self {
        RobustnessArgs {
            conditions: 1,
            start_yaw: 0.0,
            start_offset: 0.0,
        }
    }
}

impl RobustnessArgs {
    /// The spec's robustness: none when every option is at its default (one condition, the
    /// usual start), so such a run is exactly as without the options.
    pub fn spec(&self) -> Option<trot_proto::Robustness> {
        let given = self.conditions != 1 || self.start_yaw != 0.0 || self.start_offset != 0.0;
        given.then_some(trot_proto::Robustness {
            conditions: self.conditions,
            yaw_deg: self.start_yaw,
            offset_m: self.start_offset,
        })
    }
}

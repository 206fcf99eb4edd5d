//! The ground an episode walks on, and where on it the robot starts: the terrains and the
//! start perturbations of robust fitness (docs/physics.md, "Terrains and robust fitness").
//!
//! - [`Terrain::Flat`]: the template's half-space z <= 0, untouched, so an episode on it from
//!   the usual start ([`Scene::default`]) is bit for bit the episode trot always ran.
//! - [`Terrain::Slope`]: the same half-space tilted about the lateral axis, uphill along the
//!   robot's forward axis (the template's `forward`, whatever the start's yaw), through the
//!   world origin.
//! - [`Terrain::Rough`]: a rapier heightfield over the flat half-space, centred on the world
//!   origin: a square grid of vertex heights drawn uniformly from `[0, roughness]` with
//!   ChaCha8 seeded by the condition's terrain seed, triangulated by parry. It reaches
//!   [`ROUGH_REACH_BASE`] plus [`ROUGH_REACH_PER_SECOND`] per second of the window from the
//!   origin in every direction (at most [`ROUGH_REACH_MAX`]); past its edge the robot walks on
//!   at the flat plane beneath (the heights' lower bound), a step of at most `roughness` down.
//!
//! Either non-flat ground keeps the template ground's friction and collision groups. A
//! [`Condition`] turns the posed robot about the vertical through its base by a yaw and moves it
//! by an offset, then lifts it, if it needs to, until its lowest point clears the highest ground
//! under it by the spawn clearance; its fitness is then measured along its forward axis turned
//! by that yaw.

use crate::model::{INFERRED_SPAWN_CLEARANCE, RobotModel};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::prelude::*;
use trot_proto as proto;

/// Allowed slope (degrees), inclusive.
pub const SLOPE_RANGE: [f64; 2] = [-30.0, 30.0];
/// Largest roughness (m); it must be more than 0.
pub const MAX_ROUGHNESS: f64 = 0.2;
/// Allowed heightfield grid spacing (m), inclusive, and the spacing of a spec that names none.
pub const CELL_RANGE: [f64; 2] = [0.05, 1.0];
pub const DEFAULT_CELL: f64 = 0.1;
/// How far the heightfield reaches from the origin (m): this much, plus
/// [`ROUGH_REACH_PER_SECOND`] per second of the window, at most [`ROUGH_REACH_MAX`].
pub const ROUGH_REACH_BASE: f64 = 2.0;
pub const ROUGH_REACH_PER_SECOND: f64 = 1.0;
pub const ROUGH_REACH_MAX: f64 = 30.0;

/// The ground of an episode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Terrain {
    #[default]
    Flat,
    /// An inclined plane, uphill along forward by `degrees`.
    Slope { degrees: f64 },
    /// A heightfield of heights in `[0, roughness]` (m), `cell` (m) apart.
    Rough { roughness: f64, cell: f64 },
}

/// A terrain the proto gives that cannot be simulated: the field (under `settings.terrain`)
/// and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TerrainError {
    #[error("settings.terrain.{field} = {value}: must be in {range}")]
    OutOfRange {
        field: &'static str,
        value: f64,
        range: &'static str,
    },
    #[error("settings.terrain.{field} = {value}: only {kind} takes it (leave it 0)")]
    Unused {
        field: &'static str,
        value: f64,
        kind: &'static str,
    },
    #[error(
        "settings.terrain.kind = {0}: not a terrain this build knows (TERRAIN_KIND_FLAT = 0, \
         TERRAIN_KIND_SLOPE = 1, TERRAIN_KIND_ROUGH = 2)"
    )]
    UnknownKind(i32),
}

impl Terrain {
    /// The terrain `terrain` describes (unset: flat), its fields checked: each in its range,
    /// and those of other kinds 0.
    pub fn from_proto(terrain: Option<&proto::Terrain>) -> Result<Terrain, TerrainError> {
        let Some(t) = terrain else {
            return Ok(Terrain::Flat);
        };
        let kind =
            proto::TerrainKind::try_from(t.kind).map_err(|_| TerrainError::UnknownKind(t.kind))?;
        let unused = |field, value: f64, kind| {
            if value == 0.0 {
                Ok(())
            } else {
                Err(TerrainError::Unused { field, value, kind })
            }
        };
        match kind {
            proto::TerrainKind::Flat => {
                unused("slope_deg", t.slope_deg, "TERRAIN_KIND_SLOPE")?;
                unused("roughness_m", t.roughness_m, "TERRAIN_KIND_ROUGH")?;
                unused("cell_m", t.cell_m, "TERRAIN_KIND_ROUGH")?;
                Ok(Terrain::Flat)
            }
            proto::TerrainKind::Slope => {
                unused("roughness_m", t.roughness_m, "TERRAIN_KIND_ROUGH")?;
                unused("cell_m", t.cell_m, "TERRAIN_KIND_ROUGH")?;
                let [min, max] = SLOPE_RANGE;
                if !(t.slope_deg.is_finite() && (min..=max).contains(&t.slope_deg)) {
                    return Err(TerrainError::OutOfRange {
                        field: "slope_deg",
                        value: t.slope_deg,
                        range: "[-30, 30] degrees",
                    });
                }
                Ok(Terrain::Slope {
                    degrees: t.slope_deg,
                })
            }
            proto::TerrainKind::Rough => {
                unused("slope_deg", t.slope_deg, "TERRAIN_KIND_SLOPE")?;
                let roughness = t.roughness_m;
                if !(roughness.is_finite() && roughness > 0.0 && roughness <= MAX_ROUGHNESS) {
                    return Err(TerrainError::OutOfRange {
                        field: "roughness_m",
                        value: roughness,
                        range: "(0, 0.2] m",
                    });
                }
                let cell = if t.cell_m == 0.0 {
                    DEFAULT_CELL
                } else {
                    t.cell_m
                };
                let [min, max] = CELL_RANGE;
                if !(cell.is_finite() && (min..=max).contains(&cell)) {
                    return Err(TerrainError::OutOfRange {
                        field: "cell_m",
                        value: t.cell_m,
                        range: "[0.05, 1] m (0: 0.1)",
                    });
                }
                Ok(Terrain::Rough { roughness, cell })
            }
        }
    }

    /// The proto form of this terrain (unset for flat, so that a flat spec reads as before).
    pub fn to_proto(self) -> Option<proto::Terrain> {
        match self {
            Terrain::Flat => None,
            Terrain::Slope { degrees } => Some(proto::Terrain {
                kind: proto::TerrainKind::Slope.into(),
                slope_deg: degrees,
                ..Default::default()
            }),
            Terrain::Rough { roughness, cell } => Some(proto::Terrain {
                kind: proto::TerrainKind::Rough.into(),
                roughness_m: roughness,
                cell_m: cell,
                ..Default::default()
            }),
        }
    }
}

/// Where one episode of a robust evaluation starts, and on which heightfield.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Condition {
    /// The heightfield's seed ([`Terrain::Rough`] only).
    pub terrain_seed: u64,
    /// The start turned about the vertical (degrees, counter-clockwise from above).
    pub yaw_deg: f64,
    /// The start moved along world x and y (m).
    pub offset: [f64; 2],
}

impl From<&proto::Condition> for Condition {
    fn from(c: &proto::Condition) -> Condition {
        Condition {
            terrain_seed: c.terrain_seed,
            yaw_deg: c.yaw_deg,
            offset: [c.offset_x_m, c.offset_y_m],
        }
    }
}

impl From<Condition> for proto::Condition {
    fn from(c: Condition) -> proto::Condition {
        proto::Condition {
            terrain_seed: c.terrain_seed,
            yaw_deg: c.yaw_deg,
            offset_x_m: c.offset[0],
            offset_y_m: c.offset[1],
        }
    }
}

/// One episode's ground and start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Scene {
    pub terrain: Terrain,
    pub condition: Condition,
}

impl Scene {
    /// The flat plane from the usual start: the template as it is.
    fn is_plain(&self) -> bool {
        self.terrain == Terrain::Flat && self.condition.yaw_deg == 0.0 && !self.moves()
    }

    fn moves(&self) -> bool {
        self.condition.offset != [0.0, 0.0]
    }

    fn yaw(&self) -> Rotation {
        Rotation::from_rotation_z(self.condition.yaw_deg.to_radians() as Real)
    }

    /// The robot's forward and lateral axes turned by the start's yaw.
    pub(crate) fn heading(&self, model: &RobotModel) -> (Vector, Vector) {
        if self.condition.yaw_deg == 0.0 {
            return (model.forward, model.lateral);
        }
        (self.yaw() * model.forward, self.yaw() * model.lateral)
    }

    /// Sets the scene into an episode's copy of the template: the ground's shape (or a
    /// heightfield added on it) and the posed robot turned, moved and lifted clear of it. An
    /// episode of a `duration` s window. Leaves the plain scene's world untouched.
    pub(crate) fn set(
        &self,
        model: &RobotModel,
        duration: f64,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
    ) {
        if self.is_plain() {
            return;
        }
        let ground = ground_collider(model, colliders);
        match self.terrain {
            Terrain::Flat => {}
            Terrain::Slope { degrees } => {
                if let Some(collider) = ground.and_then(|handle| colliders.get_mut(handle)) {
                    let normal = slope_normal(model.forward, degrees);
                    collider.set_shape(SharedShape::halfspace(normal));
                }
            }
            Terrain::Rough { roughness, cell } => {
                if let Some(c) = ground.and_then(|handle| colliders.get(handle)) {
                    let (friction, groups) = (c.friction(), c.collision_groups());
                    let field = Heightfield::generate(
                        self.condition.terrain_seed,
                        roughness,
                        cell,
                        rough_reach(duration),
                    );
                    colliders.insert_with_parent(
                        field.collider().friction(friction).collision_groups(groups),
                        model.ground,
                        bodies,
                    );
                }
            }
        }
        self.place(model, bodies);
    }

    /// Turns and moves the posed robot, then lifts it until it clears the ground under it.
    fn place(&self, model: &RobotModel, bodies: &mut RigidBodySet) {
        let robot = model.robot_bodies();
        if self.condition.yaw_deg != 0.0 || self.moves() {
            let pivot = bodies[model.base].position().translation * Vector::new(1.0, 1.0, 0.0);
            let [dx, dy] = self.condition.offset.map(|v| v as Real);
            let shift = Pose::from_translation(pivot + Vector::new(dx, dy, 0.0))
                * Pose::from_rotation(self.yaw())
                * Pose::from_translation(-pivot);
            for &handle in &robot {
                let pose = shift * *bodies[handle].position();
                bodies[handle].set_position(pose, false);
            }
        }
        let lift = model
            .robot_colliders(bodies)
            .map(|(c, pose)| {
                let aabb = c.shape().compute_aabb(&pose);
                self.top_under(model, aabb.mins, aabb.maxs) + INFERRED_SPAWN_CLEARANCE - aabb.mins.z
            })
            .fold(0.0, Real::max);
        if lift > 0.0 {
            for handle in robot {
                let pose = bodies[handle]
                    .position()
                    .append_translation(Vector::new(0.0, 0.0, lift));
                bodies[handle].set_position(pose, false);
            }
        }
    }

    /// The highest the ground can be over the horizontal rectangle between `mins` and `maxs`
    /// (a bound, exact for the planes).
    fn top_under(&self, model: &RobotModel, mins: Vector, maxs: Vector) -> Real {
        match self.terrain {
            Terrain::Flat => 0.0,
            Terrain::Slope { degrees } => {
                let rise = (degrees.to_radians().tan()) as Real;
                [
                    (mins.x, mins.y),
                    (mins.x, maxs.y),
                    (maxs.x, mins.y),
                    (maxs.x, maxs.y),
                ]
                .into_iter()
                .map(|(x, y)| rise * Vector::new(x, y, 0.0).dot(model.forward))
                .fold(Real::MIN, Real::max)
            }
            Terrain::Rough { roughness, .. } => roughness as Real,
        }
    }
}

/// The template's ground collider (the half-space), in an episode's copy of its colliders.
fn ground_collider(model: &RobotModel, colliders: &ColliderSet) -> Option<ColliderHandle> {
    colliders
        .iter()
        .find(|(_, c)| c.parent() == Some(model.ground))
        .map(|(handle, _)| handle)
}

/// The outward normal of the plane through the origin that rises by `degrees` along
/// `forward`: `z = tan(degrees) * (p . forward)`.
fn slope_normal(forward: Vector, degrees: f64) -> Vector {
    let (sin, cos) = degrees.to_radians().sin_cos();
    Vector::Z * cos as Real - forward * sin as Real
}

/// How far from the origin the heightfield of an episode of a `duration` s window reaches (m).
pub fn rough_reach(duration: f64) -> f64 {
    (ROUGH_REACH_BASE + ROUGH_REACH_PER_SECOND * duration).min(ROUGH_REACH_MAX)
}

/// A generated heightfield: its vertex heights and its size.
#[derive(Debug, Clone, PartialEq)]
pub struct Heightfield {
    /// Vertices per side.
    pub side: usize,
    /// The heights (m), column-major as parry takes them.
    pub heights: Vec<Real>,
    /// The square's side (m).
    pub size: Real,
}

impl Heightfield {
    /// The heightfield of `seed`: a square reaching `reach` m from the origin, vertices about
    /// `cell` m apart (the nearest whole number of cells), heights uniform in `[0, roughness]`
    /// drawn in parry's column-major order.
    pub fn generate(seed: u64, roughness: f64, cell: f64, reach: f64) -> Heightfield {
        let cells = ((2.0 * reach / cell).round() as usize).max(1);
        let side = cells + 1;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let heights = (0..side * side)
            .map(|_| (rng.random::<f64>() * roughness) as Real)
            .collect();
        Heightfield {
            side,
            heights,
            size: (2.0 * reach) as Real,
        }
    }

    /// The collider: parry's heightfield is Y-up, so it is turned a quarter about x to make
    /// its heights world z.
    fn collider(self) -> ColliderBuilder {
        let quarter = Rotation::from_axis_angle(Vector::X, std::f64::consts::FRAC_PI_2 as Real);
        ColliderBuilder::heightfield(
            Array2::new(self.side, self.side, self.heights),
            Vector::new(self.size, 1.0, self.size),
        )
        .position(Pose::from_rotation(quarter))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_seed_generates_the_same_heights_and_another_seed_others() {
        let a = Heightfield::generate(7, 0.03, 0.1, 4.0);
        assert_eq!(a, Heightfield::generate(7, 0.03, 0.1, 4.0));
        let b = Heightfield::generate(8, 0.03, 0.1, 4.0);
        assert_ne!(a.heights, b.heights);
        assert_eq!((a.side, a.size), (81, 8.0));
        assert!(a.heights.iter().all(|h| (0.0..=0.03).contains(h)));
        let spread = a.heights.iter().fold(0.0, |m: Real, h| m.max(*h));
        assert!(spread > 0.025, "heights reach near the roughness: {spread}");
    }

    #[test]
    fn the_heightfield_reaches_farther_for_longer_windows_up_to_its_cap() {
        assert_eq!(rough_reach(10.0), 12.0);
        assert_eq!(rough_reach(600.0), ROUGH_REACH_MAX);
    }

    #[test]
    fn a_slope_rises_along_forward() {
        let n = slope_normal(Vector::X, 10.0);
        // A point one metre forward on the plane is tan(10 deg) up.
        let up = 10f32.to_radians().tan();
        assert!(n.dot(Vector::new(1.0, 0.0, up)).abs() < 1e-6);
        assert!(n.z > 0.9);
    }

    #[test]
    fn terrain_fields_are_checked_with_their_names_and_ranges() {
        let rough = |roughness_m, cell_m| proto::Terrain {
            kind: proto::TerrainKind::Rough.into(),
            roughness_m,
            cell_m,
            ..Default::default()
        };
        assert_eq!(
            Terrain::from_proto(Some(&rough(0.03, 0.0))),
            Ok(Terrain::Rough {
                roughness: 0.03,
                cell: DEFAULT_CELL
            })
        );
        let error = Terrain::from_proto(Some(&rough(0.5, 0.0))).unwrap_err();
        assert!(error.to_string().contains("roughness_m = 0.5"), "{error}");
        let error = Terrain::from_proto(Some(&rough(0.03, 0.01))).unwrap_err();
        assert!(error.to_string().contains("cell_m"), "{error}");
        let slope = proto::Terrain {
            kind: proto::TerrainKind::Slope.into(),
            slope_deg: 45.0,
            ..Default::default()
        };
        let error = Terrain::from_proto(Some(&slope)).unwrap_err();
        assert!(error.to_string().contains("slope_deg = 45"), "{error}");
        let mixed = proto::Terrain {
            roughness_m: 0.03,
            ..slope
        };
        assert!(matches!(
            Terrain::from_proto(Some(&mixed)),
            Err(TerrainError::Unused { .. })
        ));
        assert_eq!(Terrain::from_proto(None), Ok(Terrain::Flat));
        for terrain in [
            Terrain::Slope { degrees: 5.0 },
            Terrain::Rough {
                roughness: 0.03,
                cell: 0.1,
            },
        ] {
            assert_eq!(
                Terrain::from_proto(terrain.to_proto().as_ref()),
                Ok(terrain)
            );
        }
    }
}

//! The rapier template of a loaded robot standing on its ground.
//!
//! Building a model is the slow part of loading (meshes are read and turned into convex hulls),
//! so it happens once per robot; every episode clones the template's sets and steps its own
//! copy. Choices made here, each documented in docs/physics.md:
//! - links become rigid bodies joined by impulse joints (3x faster than multibody joints on the
//!   paper's robot, and accurate enough with force-based motors);
//! - collision meshes become convex hulls (triangle meshes against the ground are ~100x slower),
//!   simplified to a few dozen vertices ([`crate::hull`]);
//! - the robot's links collide with the ground only, not with each other (PyBullet's default
//!   for URDFs, the paper's simulator);
//! - driven joints get force-based position motors with the manifest's gains, since
//!   rapier3d-urdf ignores the URDF's effort limits.

use crate::bundle::RobotBundle;
use crate::bundle_error::BundleError;
use crate::gait::GaitBounds;
use crate::hull::{self, MAX_HULL_VERTICES};
use crate::manifest::MotorGains;
use rapier3d::glamx::EulerRot;
use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::prelude::*;
use rapier3d_urdf::urdf_rs::Geometry;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfRobot};

/// Gap left under the lowest collision shape when the spawn height is inferred (m).
pub(crate) const INFERRED_SPAWN_CLEARANCE: Real = 0.02;
const ROBOT_GROUP: Group = Group::GROUP_1;
const GROUND_GROUP: Group = Group::GROUP_2;

/// A driven joint of the template, in gait order.
#[derive(Debug, Clone)]
pub struct Motor {
    pub name: String,
    pub joint: ImpulseJointHandle,
    pub body1: RigidBodyHandle,
    pub body2: RigidBodyHandle,
    pub gains: MotorGains,
}

/// A joint of the kinematic tree, listed parents before children.
#[derive(Debug, Clone)]
pub struct TreeJoint {
    pub joint: ImpulseJointHandle,
    pub parent: RigidBodyHandle,
    pub child: RigidBodyHandle,
    /// Index of the gait's driven joint, if the joint is driven.
    pub motor: Option<usize>,
}

/// What `trot robot show` prints about a link.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LinkSummary {
    pub name: String,
    pub mass: f64,
    pub colliders: usize,
}

#[derive(Debug, Clone)]
pub struct RobotModel {
    pub name: String,
    pub bounds: GaitBounds,
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    pub joints: ImpulseJointSet,
    pub base: RigidBodyHandle,
    pub ground: RigidBodyHandle,
    pub motors: Vec<Motor>,
    pub tree: Vec<TreeJoint>,
    /// Whether the manifest left the spawn height to be inferred.
    pub auto_height: bool,
    /// The base's up axis in its own frame (world +Z at spawn).
    pub base_up: Vector,
    /// Unit horizontal world directions: forward, and lateral (left of forward).
    pub forward: Vector,
    pub lateral: Vector,
    pub spawn_height: f64,
    pub links: Vec<LinkSummary>,
    /// Largest distance by which a simplified collision hull falls inside its mesh (m).
    pub hull_deviation: f64,
    /// The bundle's safety envelope, whose ramps episodes play; `None` without `[safety]`.
    pub envelope: Option<crate::envelope::Envelope>,
}

impl RobotModel {
    pub fn build(bundle: &RobotBundle) -> Result<RobotModel, BundleError> {
        let manifest = &bundle.manifest;
        let friction = manifest.contact.friction as Real;
        let [roll, pitch, yaw] = manifest.spawn.rpy.map(|v| v as Real);
        let rotation = Rotation::from_euler(EulerRot::ZYX, yaw, pitch, roll);
        let robot_groups =
            InteractionGroups::new(ROBOT_GROUP, GROUND_GROUP, InteractionTestMode::And);
        let options = UrdfLoaderOptions {
            mesh_converter: Some(MeshConverter::ConvexHull),
            shift: Pose::from_rotation(rotation),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction(friction)
                .collision_groups(robot_groups),
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..UrdfLoaderOptions::default()
        };
        let robot = &bundle.urdf.robot;
        let mesh_dir = bundle
            .urdf_path
            .parent()
            .unwrap_or(std::path::Path::new("."));
        let mut loaded = UrdfRobot::from_robot(robot, options, mesh_dir);
        check_meshes_loaded(bundle, &loaded)?;
        let hull_deviation = simplify_hulls(&mut loaded);

        let lowest = lowest_point(&loaded).ok_or_else(|| {
            BundleError::Robot("the robot has no collision shape to stand on".into())
        })?;
        let height = match manifest.spawn.height {
            Some(height) => height as Real,
            None => INFERRED_SPAWN_CLEARANCE - lowest,
        };
        loaded.append_transform(&Pose::from_translation(Vector::new(0.0, 0.0, height)));

        let links = loaded
            .links
            .iter()
            .map(|link| LinkSummary {
                name: robot.links[link.urdf_link_index].name.clone(),
                mass: robot.links[link.urdf_link_index].inertial.mass.value,
                colliders: link.colliders.len(),
            })
            .collect();
        let base_link = loaded
            .links
            .iter()
            .position(|link| link.urdf_link_index == bundle.urdf.root_link)
            .ok_or_else(|| BundleError::Robot("the URDF's root link was not loaded".into()))?;
        // urdf joint index -> position in the loaded joint list.
        let joint_of = |urdf_index: usize| {
            loaded.joints.iter().position(|j| {
                j.urdf_joint_index == urdf_index
                    || j.merged_urdf_joint_indices.contains(&urdf_index)
            })
        };
        let driven: Vec<(usize, usize)> = manifest
            .joints
            .iter()
            .enumerate()
            .map(|(gait_index, driven)| {
                let urdf_index = robot
                    .joints
                    .iter()
                    .position(|j| j.name == driven.name)
                    .and_then(joint_of)
                    .ok_or_else(|| BundleError::Joint {
                        joint: driven.name.clone(),
                        problem: "was not loaded as a joint".into(),
                    })?;
                Ok((gait_index, urdf_index))
            })
            .collect::<Result<_, BundleError>>()?;

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut joints = ImpulseJointSet::new();
        let handles = loaded.insert_using_impulse_joints(&mut bodies, &mut colliders, &mut joints);
        // The ground is the half-space z <= 0. A large box instead (500 m) lets f32 contact
        // maths go wrong for capsules lying on it, launching robots at tens of m/s.
        let ground = bodies.insert(RigidBodyBuilder::fixed());
        colliders.insert_with_parent(
            ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vector::Z))
                .friction(friction)
                .collision_groups(InteractionGroups::new(
                    GROUND_GROUP,
                    ROBOT_GROUP,
                    InteractionTestMode::And,
                )),
            ground,
            &mut bodies,
        );

        let motors: Vec<Motor> = driven
            .into_iter()
            .map(|(gait_index, loaded_index)| {
                let handle = &handles.joints[loaded_index];
                let gains = manifest.gains(gait_index);
                if let Some(joint) = joints.get_mut(handle.joint, false) {
                    joint
                        .data
                        .set_motor_model(JointAxis::AngX, MotorModel::ForceBased)
                        .set_motor_max_force(JointAxis::AngX, gains.max_force as Real);
                }
                Motor {
                    name: manifest.joints[gait_index].name.clone(),
                    joint: handle.joint,
                    body1: handle.link1,
                    body2: handle.link2,
                    gains,
                }
            })
            .collect();

        let forward = {
            let [x, y, _] = manifest.spawn.forward.map(|v| v as Real);
            Vector::new(x, y, 0.0).normalize()
        };
        let base = handles.links[base_link].body;
        let tree = kinematic_tree(&joints, base, &motors);
        Ok(RobotModel {
            name: bundle.name.clone(),
            bounds: GaitBounds::from_manifest(manifest),
            bodies,
            colliders,
            joints,
            base,
            ground,
            motors,
            tree,
            auto_height: manifest.spawn.height.is_none(),
            base_up: rotation.inverse() * Vector::Z,
            forward,
            lateral: Vector::Z.cross(forward),
            spawn_height: height as f64,
            links,
            hull_deviation,
            envelope: bundle.envelope.clone(),
        })
    }

    /// The robot's bodies posed with driven joint `j` at `angles[j]` (other joints at rest),
    /// placed at the spawn height but never less than the spawn clearance above the ground:
    /// the state an episode starts from.
    pub fn posed_bodies(&self, angles: &[f64]) -> RigidBodySet {
        let mut bodies = self.bodies.clone();
        for link in &self.tree {
            let Some(joint) = self.joints.get(link.joint) else {
                continue;
            };
            let angle = link.motor.map_or(0.0, |m| angles[m]) as Real;
            let turn = Pose::from_rotation(Rotation::from_axis_angle(Vector::X, angle));
            let pose = *bodies[link.parent].position()
                * joint.data.local_frame1
                * turn
                * joint.data.local_frame2.inverse();
            bodies[link.child].set_position(pose, false);
        }
        let lowest = self
            .robot_colliders(&bodies)
            .map(|(c, pose)| c.shape().compute_aabb(&pose).mins.z)
            .fold(Real::MAX, Real::min);
        let lift = INFERRED_SPAWN_CLEARANCE - lowest;
        let lift = if self.auto_height {
            lift
        } else {
            lift.max(0.0)
        };
        for handle in self.robot_bodies() {
            let body = &mut bodies[handle];
            let pose = body
                .position()
                .prepend_translation(Vector::new(0.0, 0.0, lift));
            body.set_position(pose, false);
        }
        bodies
    }

    /// The robot's bodies: every link of the kinematic tree, then the base.
    pub(crate) fn robot_bodies(&self) -> Vec<RigidBodyHandle> {
        self.tree
            .iter()
            .map(|l| l.child)
            .chain([self.base])
            .collect()
    }

    /// The robot's colliders (the ground's left out), each with its world pose when the
    /// bodies are posed as in `bodies`, a copy of the template's set.
    pub fn robot_colliders<'a>(
        &'a self,
        bodies: &'a RigidBodySet,
    ) -> impl Iterator<Item = (&'a Collider, Pose)> + 'a {
        self.colliders
            .iter()
            .filter(|(_, c)| c.parent().is_some_and(|p| p != self.ground))
            .filter_map(|(_, c)| {
                let body = &bodies[c.parent()?];
                Some((c, *body.position() * *c.position_wrt_parent()?))
            })
    }

    /// Total mass of the robot (kg).
    pub fn mass(&self) -> f64 {
        self.links.iter().map(|l| l.mass).sum()
    }
}

/// The joints reachable from `base`, parents before children.
fn kinematic_tree(
    joints: &ImpulseJointSet,
    base: RigidBodyHandle,
    motors: &[Motor],
) -> Vec<TreeJoint> {
    let mut tree = Vec::new();
    let mut frontier = vec![base];
    while let Some(parent) = frontier.pop() {
        let mut children: Vec<_> = joints
            .iter()
            .filter(|(_, j)| j.body1() == parent)
            .map(|(handle, j)| TreeJoint {
                joint: handle,
                parent,
                child: j.body2(),
                motor: motors.iter().position(|m| m.joint == handle),
            })
            .collect();
        frontier.extend(children.iter().map(|c| c.child));
        tree.append(&mut children);
    }
    tree
}

/// rapier3d-urdf drops a mesh it cannot read without a word; a link that asked for more
/// collision shapes than it got has such a mesh.
fn check_meshes_loaded(bundle: &RobotBundle, loaded: &UrdfRobot) -> Result<(), BundleError> {
    let robot = &bundle.urdf.robot;
    for link in &loaded.links {
        let urdf_link = &robot.links[link.urdf_link_index];
        let wanted = urdf_link
            .collision
            .iter()
            .filter(
                |c| !matches!(c.geometry, Geometry::Box { size } if size.iter().all(|s| *s == 0.0)),
            )
            .count();
        if link.colliders.len() < wanted {
            let files: Vec<_> = bundle
                .meshes()
                .iter()
                .filter(|m| m.link == urdf_link.name)
                .map(|m| m.path.display().to_string())
                .collect();
            return Err(BundleError::Mesh {
                link: urdf_link.name.clone(),
                file: files.join(", "),
                problem: "could not be read as a mesh, or its convex hull is degenerate".into(),
            });
        }
    }
    Ok(())
}

/// Replaces every convex hull of more than [`MAX_HULL_VERTICES`] vertices by its simplified
/// hull; returns the largest deviation (m).
fn simplify_hulls(loaded: &mut UrdfRobot) -> f64 {
    let mut deviation: Real = 0.0;
    for collider in loaded.links.iter_mut().flat_map(|link| &mut link.colliders) {
        if let Some(simplified) =
            hull::simplify(collider.collider.shared_shape(), MAX_HULL_VERTICES)
        {
            deviation = deviation.max(simplified.deviation);
            collider.collider.set_shape(simplified.shape);
        }
    }
    deviation as f64
}

/// The lowest z of any collision shape of the loaded (not yet inserted) robot.
fn lowest_point(loaded: &UrdfRobot) -> Option<Real> {
    loaded
        .links
        .iter()
        .flat_map(|link| {
            let body_pose = *link.body.position();
            link.colliders.iter().map(move |c| {
                let pose = body_pose * *c.collider.position();
                c.collider.shape().compute_aabb(&pose).mins.z
            })
        })
        .reduce(Real::min)
}

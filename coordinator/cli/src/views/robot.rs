//! What was loaded from a robot bundle, as `trot robot show` prints it (`--json` or text), and
//! the bundles a coordinator keeps, as `trot robot list` prints them.

use serde::{Serialize, Serializer};
use std::fmt::Write;
use std::path::Path;
use trot_worker::bundle::ManifestSource;
use trot_worker::manifest::{MotorGains, Range};
use trot_worker::model::LinkSummary;
use trot_worker::urdf::MeshFile;
use trot_worker::{Envelope, RobotBundle, RobotModel};

#[derive(Debug, Serialize)]
pub struct RobotView<'a> {
    name: &'a str,
    /// Where the manifest came from: its file, or how it was made without one.
    manifest: String,
    urdf: &'a Path,
    mass_kg: f64,
    spawn: SpawnView,
    friction: f64,
    omega: Range,
    links: &'a [LinkSummary],
    joints: Vec<JointView<'a>>,
    driven_joints: Vec<DrivenJointView<'a>>,
    /// The mesh files (in JSON, their paths only).
    #[serde(serialize_with = "mesh_paths")]
    meshes: &'a [MeshFile],
    /// The safety envelope (`[safety]`); absent without one.
    #[serde(skip_serializing_if = "Option::is_none")]
    safety: Option<&'a Envelope>,
}

#[derive(Debug, Serialize)]
struct SpawnView {
    /// The base's height at spawn (m), as the model placed it.
    height: f64,
    rpy: [f64; 3],
    forward: [f64; 3],
}

/// A URDF joint.
#[derive(Debug, Serialize)]
struct JointView<'a> {
    name: &'a str,
    #[serde(rename = "type")]
    kind: String,
    parent: &'a str,
    child: &'a str,
}

/// A joint the gait drives: its bounds (rad) and motor.
#[derive(Debug, Serialize)]
struct DrivenJointView<'a> {
    name: &'a str,
    amplitude: Range,
    phase: Range,
    offset: Range,
    motor: MotorGains,
}

fn mesh_paths<S: Serializer>(meshes: &&[MeshFile], serializer: S) -> Result<S::Ok, S::Error> {
    serializer.collect_seq(meshes.iter().map(|m| &m.path))
}

impl<'a> RobotView<'a> {
    pub fn new(bundle: &'a RobotBundle, model: &'a RobotModel) -> RobotView<'a> {
        let manifest = &bundle.manifest;
        RobotView {
            name: &bundle.name,
            manifest: match &bundle.manifest_source {
                ManifestSource::File(path) => path.display().to_string(),
                ManifestSource::Inferred => "inferred from the URDF (no robot.toml)".into(),
                ManifestSource::Builtin => "built into trot".into(),
            },
            urdf: &bundle.urdf_path,
            mass_kg: model.mass(),
            spawn: SpawnView {
                height: model.spawn_height,
                rpy: manifest.spawn.rpy,
                forward: manifest.spawn.forward,
            },
            friction: manifest.contact.friction,
            omega: manifest.omega,
            links: &model.links,
            joints: bundle
                .urdf
                .robot
                .joints
                .iter()
                .map(|j| JointView {
                    name: &j.name,
                    kind: format!("{:?}", j.joint_type).to_lowercase(),
                    parent: &j.parent.link,
                    child: &j.child.link,
                })
                .collect(),
            driven_joints: manifest
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| DrivenJointView {
                    name: &j.name,
                    amplitude: j.amplitude,
                    phase: j.phase,
                    offset: j.offset,
                    motor: manifest.gains(i),
                })
                .collect(),
            meshes: bundle.meshes(),
            safety: bundle.envelope.as_ref(),
        }
    }

    pub fn text(&self) -> Result<String, std::fmt::Error> {
        let mut out = String::new();
        writeln!(out, "robot     {}", self.name)?;
        writeln!(out, "manifest  {}", self.manifest)?;
        writeln!(out, "urdf      {}", self.urdf.display())?;
        writeln!(
            out,
            "mass      {:.3} kg in {} links, {} joints ({} driven)",
            self.mass_kg,
            self.links.len(),
            self.joints.len(),
            self.driven_joints.len()
        )?;
        writeln!(
            out,
            "spawn     base at {:.3} m, rpy {:?} rad, forward {:?}",
            self.spawn.height, self.spawn.rpy, self.spawn.forward
        )?;
        writeln!(out, "friction  {}", self.friction)?;
        if let Some(safety) = self.safety {
            let cap = |cap: Option<f64>, unit: &str| {
                cap.map_or("no cap".to_string(), |cap| format!("{cap} {unit}"))
            };
            writeln!(
                out,
                "safety    peak speed {}, peak acceleration {}, ramp-in {} s, ramp-out {} s",
                cap(safety.max_speed, "rad/s"),
                cap(safety.max_acceleration, "rad/s^2"),
                safety.ramp.ramp_in,
                safety.ramp.ramp_out
            )?;
        }
        writeln!(out, "\nlinks (mass kg, collision shapes)")?;
        for link in self.links {
            writeln!(
                out,
                "  {:<28} {:>8.4} {:>3}",
                link.name, link.mass, link.colliders
            )?;
        }
        writeln!(out, "\njoints")?;
        for joint in &self.joints {
            writeln!(
                out,
                "  {:<28} {:<10} {} -> {}",
                joint.name, joint.kind, joint.parent, joint.child
            )?;
        }
        writeln!(
            out,
            "\ngait: omega in {:?} rad/s; per driven joint, in gait order (rad)",
            self.omega
        )?;
        writeln!(
            out,
            "  {:<3} {:<28} {:<14} {:<14} {:<16} motor (stiffness, damping, max force)",
            "#", "joint", "amplitude", "phase", "offset"
        )?;
        let range = |[a, b]: Range| format!("[{a:.3}, {b:.3}]");
        for (i, joint) in self.driven_joints.iter().enumerate() {
            writeln!(
                out,
                "  {:<3} {:<28} {:<14} {:<14} {:<16} {}, {}, {}",
                i + 1,
                joint.name,
                range(joint.amplitude),
                range(joint.phase),
                range(joint.offset),
                joint.motor.stiffness,
                joint.motor.damping,
                joint.motor.max_force
            )?;
        }
        if !self.meshes.is_empty() {
            writeln!(out, "\nmeshes (as convex hulls)")?;
            for mesh in self.meshes {
                writeln!(out, "  {:<28} {}", mesh.link, mesh.path.display())?;
            }
        }
        Ok(out)
    }
}

/// A bundle uploaded to a coordinator, as `trot robot list --json` prints it.
#[derive(Debug, Serialize)]
pub struct UploadView<'a> {
    hash: &'a str,
    robot: &'a str,
    size: u64,
}

impl<'a> From<&'a trot_proto::UploadBundleResponse> for UploadView<'a> {
    fn from(upload: &'a trot_proto::UploadBundleResponse) -> UploadView<'a> {
        UploadView {
            hash: &upload.hash,
            robot: &upload.robot,
            size: upload.size,
        }
    }
}

/// `trot robot list`: one line per uploaded bundle, the oldest first.
pub fn uploads_table(
    uploads: &[trot_proto::UploadBundleResponse],
) -> Result<String, std::fmt::Error> {
    let mut out = format!("{:<64}  {:<20} {:>10}\n", "hash", "robot", "bytes");
    for upload in uploads {
        writeln!(
            out,
            "{:<64}  {:<20} {:>10}",
            upload.hash, upload.robot, upload.size
        )?;
    }
    Ok(out)
}

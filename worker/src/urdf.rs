//! Reading a URDF and refusing a broken one before rapier sees it.
//!
//! rapier3d-urdf trusts its input: a joint naming a missing link panics, a mesh it cannot read
//! silently becomes no collider at all. So every structural fact the loader relies on is
//! checked here, and every collision mesh is resolved to a real file inside the bundle folder.
//! The checked robot has its mesh file names rewritten to absolute paths.

use crate::bundle_error::BundleError;
use rapier3d_urdf::urdf_rs::{self, Geometry, JointType, Robot};
use std::collections::{HashMap, HashSet};
use std::path::{Component, Path, PathBuf};

/// Mesh formats rapier's mesh loader reads (by file extension, lower case).
pub const MESH_FORMATS: [&str; 3] = ["stl", "obj", "dae"];

/// Most links, and most joints, a URDF may have: far more than any legged robot needs (the
/// paper's has 13 links), few enough that the checks below (walking up the tree from every
/// link is quadratic in a chain's length) and the model's build stay quick on any input.
pub const MAX_LINKS: usize = 1024;
pub const MAX_JOINTS: usize = 1024;

/// A collision mesh of the robot, resolved to its file.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshFile {
    pub link: String,
    pub path: PathBuf,
}

/// A URDF read from `path`, structurally sound, with its collision meshes resolved under `root`.
#[derive(Debug, Clone)]
pub struct CheckedUrdf {
    pub robot: Robot,
    pub meshes: Vec<MeshFile>,
    /// Index (into `robot.links`) of the single root link.
    pub root_link: usize,
}

/// Reads and checks the URDF at `path`; collision meshes must lie inside `root`.
pub fn read(path: &Path, root: &Path) -> Result<CheckedUrdf, BundleError> {
    let text = std::fs::read_to_string(path).map_err(BundleError::io(path))?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| BundleError::Urdf {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    check(robot, path, Some(root))
}

/// Checks a parsed URDF that came from `path`. Collision meshes are resolved beside `path` and
/// must lie inside `mesh_root`; with no `mesh_root` (a URDF that is not on disk) any mesh is
/// refused.
pub fn check(
    mut robot: Robot,
    path: &Path,
    mesh_root: Option<&Path>,
) -> Result<CheckedUrdf, BundleError> {
    let invalid = |message: String| BundleError::Urdf {
        path: path.to_path_buf(),
        message,
    };
    check_size(&robot).map_err(invalid)?;
    let root_link = check_tree(&robot).map_err(invalid)?;
    check_numbers(&robot).map_err(invalid)?;
    check_free_root(&robot, root_link).map_err(invalid)?;
    let urdf_dir = path.parent().unwrap_or(Path::new("."));
    let meshes = resolve_meshes(&mut robot, urdf_dir, mesh_root)?;
    Ok(CheckedUrdf {
        robot,
        meshes,
        root_link,
    })
}

/// At most [`MAX_LINKS`] links and [`MAX_JOINTS`] joints, checked before anything that
/// grows faster than their number.
fn check_size(robot: &Robot) -> Result<(), String> {
    for (count, what, max) in [
        (robot.links.len(), "links", MAX_LINKS),
        (robot.joints.len(), "joints", MAX_JOINTS),
    ] {
        if count > max {
            return Err(format!(
                "the robot has {count} {what}: at most {max} are allowed"
            ));
        }
    }
    Ok(())
}

/// The links and joints must form one tree: unique names, joints between existing links, one
/// parent per link, one root, no cycles. Returns the root link's index.
fn check_tree(robot: &Robot) -> Result<usize, String> {
    if robot.links.is_empty() {
        return Err("the robot has no link".into());
    }
    let mut links = HashMap::new();
    for (i, link) in robot.links.iter().enumerate() {
        if links.insert(link.name.as_str(), i).is_some() {
            return Err(format!("link '{}' is defined twice", link.name));
        }
    }
    let mut joint_names = HashSet::new();
    let mut parent_of = HashMap::new();
    for joint in &robot.joints {
        if !joint_names.insert(joint.name.as_str()) {
            return Err(format!("joint '{}' is defined twice", joint.name));
        }
        for end in [&joint.parent.link, &joint.child.link] {
            if !links.contains_key(end.as_str()) {
                return Err(format!(
                    "joint '{}' names link '{end}', which the URDF does not define",
                    joint.name
                ));
            }
        }
        if let Some(other) = parent_of.insert(joint.child.link.as_str(), joint) {
            return Err(format!(
                "link '{}' is the child of two joints, '{}' and '{}'",
                joint.child.link, other.name, joint.name
            ));
        }
    }
    let roots: Vec<_> = robot
        .links
        .iter()
        .filter(|link| !parent_of.contains_key(link.name.as_str()))
        .map(|link| link.name.as_str())
        .collect();
    // Every link has at most one parent, so walking up from any link either reaches a root or
    // loops; with exactly one root and no loop, the links form a tree.
    for link in &robot.links {
        let mut seen = HashSet::new();
        let mut at = link.name.as_str();
        while let Some(joint) = parent_of.get(at) {
            if !seen.insert(at) {
                return Err(format!("joints form a cycle through link '{at}'"));
            }
            at = joint.parent.link.as_str();
        }
    }
    match roots.as_slice() {
        [root] => Ok(links[root]),
        [] => Err("no root link: every link is a joint's child".into()),
        many => Err(format!(
            "the robot has {} root links ({}): all links must hang from one",
            many.len(),
            many.join(", ")
        )),
    }
}

/// Masses and inertias must be finite and not negative; joint axes must be finite.
fn check_numbers(robot: &Robot) -> Result<(), String> {
    for link in &robot.links {
        let inertial = &link.inertial;
        let i = &inertial.inertia;
        let values = [
            inertial.mass.value,
            i.ixx,
            i.iyy,
            i.izz,
            i.ixy,
            i.ixz,
            i.iyz,
        ];
        if values.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "link '{}' has a non-finite mass or inertia",
                link.name
            ));
        }
        if inertial.mass.value < 0.0 {
            return Err(format!(
                "link '{}' has a negative mass ({})",
                link.name, inertial.mass.value
            ));
        }
    }
    for joint in &robot.joints {
        if joint.axis.xyz.iter().any(|v| !v.is_finite()) {
            return Err(format!("joint '{}' has a non-finite axis", joint.name));
        }
        let moving = matches!(
            joint.joint_type,
            JointType::Revolute | JointType::Continuous
        );
        if moving && joint.axis.xyz.iter().all(|v| *v == 0.0) {
            return Err(format!("joint '{}' has a zero axis", joint.name));
        }
    }
    if robot
        .links
        .iter()
        .all(|link| link.inertial.mass.value == 0.0)
    {
        return Err("every link has zero mass".into());
    }
    Ok(())
}

/// The link name that, by URDF convention (ROS, Gazebo), is the world itself: a joint from it
/// fixes the robot in the world.
const WORLD_LINK: &str = "world";

/// The root link must be free to move, or the robot cannot walk: a root named
/// [`WORLD_LINK`] is the world, holding its child by a joint, and a massless root is a body
/// the simulation never moves (rapier3d-urdf also turns an empty root on a fixed joint into a
/// fixed body). Either way every episode would walk 0 m.
fn check_free_root(robot: &Robot, root_link: usize) -> Result<(), String> {
    let root = &robot.links[root_link].name;
    if root == WORLD_LINK {
        let held: Vec<String> = robot
            .joints
            .iter()
            .filter(|joint| joint.parent.link == *root)
            .map(|joint| format!("joint '{}' to link '{}'", joint.name, joint.child.link))
            .collect();
        return Err(format!(
            "the robot is fixed to the world by {} (its root link '{WORLD_LINK}' is the world \
             itself to URDF tools): a robot held in place cannot walk; remove link \
             '{WORLD_LINK}' and that joint, so that the robot's base is its root link",
            held.join(", ")
        ));
    }
    if robot.links[root_link].inertial.mass.value == 0.0 {
        return Err(format!(
            "the root link '{root}' has no mass: the simulation never moves a massless body, \
             so the robot would be held in place and could not walk; give '{root}' an \
             <inertial> mass, or make its child the root"
        ));
    }
    Ok(())
}

/// Resolves every collision mesh to an existing file inside `root` (canonical), and rewrites its file
/// name to the absolute path. `package://NAME/rest` is looked up as `rest` beside the URDF,
/// then one folder up (the usual `urdf/` beside `meshes/` layout).
fn resolve_meshes(
    robot: &mut Robot,
    urdf_dir: &Path,
    root: Option<&Path>,
) -> Result<Vec<MeshFile>, BundleError> {
    let mut meshes = Vec::new();
    for link in &mut robot.links {
        for collision in &mut link.collision {
            let Geometry::Mesh { filename, .. } = &mut collision.geometry else {
                continue;
            };
            let Some(root) = root else {
                return Err(BundleError::Mesh {
                    link: link.name.clone(),
                    file: filename.clone(),
                    problem: "a URDF that is not read from a folder cannot use meshes".into(),
                });
            };
            let path = resolve_mesh(filename, urdf_dir, root, &link.name)?;
            *filename = path.to_string_lossy().into_owned();
            meshes.push(MeshFile {
                link: link.name.clone(),
                path,
            });
        }
    }
    Ok(meshes)
}

fn resolve_mesh(
    filename: &str,
    urdf_dir: &Path,
    root: &Path,
    link: &str,
) -> Result<PathBuf, BundleError> {
    let error = |problem: String| BundleError::Mesh {
        link: link.to_string(),
        file: filename.to_string(),
        problem,
    };
    let candidates: Vec<PathBuf> = if let Some(rest) = filename.strip_prefix("package://") {
        let rest = rest.split_once('/').map(|(_, rest)| rest).unwrap_or("");
        vec![urdf_dir.join(rest), urdf_dir.join("..").join(rest)]
    } else if let Some(rest) = filename.strip_prefix("file://") {
        vec![PathBuf::from(rest)]
    } else {
        vec![urdf_dir.join(filename)]
    };
    let extension = Path::new(filename)
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if !MESH_FORMATS.contains(&extension.as_str()) {
        return Err(error(format!(
            "unsupported mesh format '{extension}' (supported: {})",
            MESH_FORMATS.join(", ")
        )));
    }
    for candidate in &candidates {
        // Refuse `..` escapes even when the target is missing, so the message says why.
        if let Ok(path) = candidate.canonicalize() {
            if !path.starts_with(root) {
                return Err(error(format!(
                    "resolves to {}, outside the bundle folder {}",
                    path.display(),
                    root.display()
                )));
            }
            return Ok(path);
        }
        if lexically_escapes(candidate, root) {
            return Err(error(format!(
                "points outside the bundle folder {}",
                root.display()
            )));
        }
    }
    Err(error(format!(
        "no such file (looked for {})",
        candidates
            .iter()
            .map(|c| c.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )))
}

/// Whether `path`, with `.` and `..` folded without touching the disk, leaves `root`.
fn lexically_escapes(path: &Path, root: &Path) -> bool {
    !folded(path).starts_with(root)
}

/// `path` made absolute (from the current folder) with `.` and `..` folded, without touching
/// the disk: where a path that may not exist points.
pub(crate) fn folded(path: &Path) -> PathBuf {
    let absolute = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(path)
    };
    let mut folded = PathBuf::new();
    for component in absolute.components() {
        match component {
            Component::ParentDir => {
                folded.pop();
            }
            Component::CurDir => {}
            other => folded.push(other),
        }
    }
    folded
}

/// The revolute and continuous joints, in URDF order.
pub fn movable_joints(robot: &Robot) -> Vec<crate::manifest::JointInfo<'_>> {
    robot
        .joints
        .iter()
        .filter_map(|joint| match joint.joint_type {
            JointType::Revolute => Some(crate::manifest::JointInfo {
                name: &joint.name,
                limits: Some((joint.limit.lower, joint.limit.upper)),
            }),
            JointType::Continuous => Some(crate::manifest::JointInfo {
                name: &joint.name,
                limits: None,
            }),
            _ => None,
        })
        .collect()
}

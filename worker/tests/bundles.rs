//! Loading robot bundles: every accepted form, and every broken one refused with an error
//! that names the file, field or joint.

mod common;

use common::*;
use std::path::Path;
use trot_worker::{BundleError, RobotBundle, RobotModel};

/// A leg shape, for the tests that do not care which.
const SPHERE: &str = r#"<sphere radius="0.03"/>"#;

/// A leg geometry: the mesh at `filename`.
fn mesh(filename: &str) -> String {
    format!(r#"<mesh filename="{filename}"/>"#)
}

/// A folder holding `r.urdf`, the one-leg robot of `leg_geometry`, and the files `others`.
fn one_leg_with(leg_geometry: &str, others: &[(&str, &str)]) -> tempfile::TempDir {
    let urdf = one_leg_urdf(leg_geometry);
    folder_with(&[&[("r.urdf", urdf.as_str())], others].concat())
}

/// Asserts that the bundle at `path` is refused, loading or building, with a message that
/// contains every `needle`.
fn assert_refused_naming(path: &Path, needles: &[&str]) {
    let message = RobotBundle::load(path)
        .and_then(|bundle| RobotModel::build(&bundle).map(|_| ()))
        .expect_err("the bundle should be refused")
        .to_string();
    for needle in needles {
        assert!(message.contains(needle), "no '{needle}' in: {message}");
    }
}

/// How many of the model's colliders are convex hulls (of meshes).
fn hulls(model: &RobotModel) -> usize {
    model
        .colliders
        .iter()
        .filter(|(_, c)| c.shape().as_convex_polyhedron().is_some())
        .count()
}

#[test]
fn a_bare_urdf_loads_with_inferred_defaults() {
    let dir = folder_with(&[(
        "oneleg.urdf",
        &one_leg_urdf(r#"<cylinder radius="0.02" length="0.1"/>"#),
    )]);
    for path in [dir.path().to_path_buf(), dir.path().join("oneleg.urdf")] {
        let bundle = RobotBundle::load(&path).unwrap();
        let joint = &bundle.manifest.joints[0];
        assert_eq!(joint.name, "hip");
        // Bounds from the joint limits [-0.8, 0.6]: amplitude at most half the range.
        assert_eq!(joint.amplitude, [0.0, 0.5]);
        assert_eq!(joint.offset, [-0.5, 0.5]);
        let model = RobotModel::build(&bundle).unwrap();
        assert_eq!(model.motors.len(), 1);
        assert!(model.spawn_height > 0.0);
    }
}

#[test]
fn every_primitive_shape_loads() {
    for geometry in [
        r#"<box size="0.05 0.05 0.1"/>"#,
        r#"<cylinder radius="0.02" length="0.1"/>"#,
        r#"<sphere radius="0.03"/>"#,
        r#"<capsule radius="0.02" length="0.1"/>"#,
    ] {
        let dir = one_leg_with(geometry, &[]);
        let model = RobotModel::build(&RobotBundle::load(dir.path()).unwrap()).unwrap();
        assert_eq!(model.links[1].colliders, 1, "{geometry}");
    }
}

#[test]
fn stl_obj_and_collada_meshes_become_convex_hulls() {
    for (file, contents) in [
        ("meshes/leg.stl", stl_cube(0.05)),
        ("meshes/leg.obj", obj_cube(0.05)),
        ("meshes/leg.dae", dae_cube(0.05)),
    ] {
        let dir = one_leg_with(&mesh(file), &[(file, &contents)]);
        let bundle = RobotBundle::load(dir.path()).unwrap();
        assert_eq!(bundle.meshes().len(), 1);
        let model = RobotModel::build(&bundle).unwrap();
        assert_eq!(hulls(&model), 1, "{file}");
    }
}

#[test]
fn ros_package_uris_resolve_inside_the_bundle() {
    let geometry = r#"<mesh filename="package://oneleg/meshes/leg.stl"/>"#;
    let dir = folder_with(&[
        ("urdf/r.urdf", &one_leg_urdf(geometry)),
        ("meshes/leg.stl", &stl_cube(0.05)),
        (
            "robot.toml",
            "urdf = 'urdf/r.urdf'\n[[joint]]\nname = 'hip'\namplitude = [0, 0.3]\noffset = [0, 0]\n",
        ),
    ]);
    let bundle = RobotBundle::load(dir.path()).unwrap();
    assert!(bundle.meshes()[0].path.ends_with("meshes/leg.stl"));
}

#[test]
fn a_missing_urdf_is_named() {
    let dir = folder_with(&[("robot.toml", "urdf = 'nowhere.urdf'\n")]);
    assert_refused_naming(dir.path(), &["nowhere.urdf"]);
}

#[test]
fn a_missing_urdf_is_named_with_where_it_belongs_and_the_bundle_s_readme() {
    let readme = "The URDF comes from elsewhere: put it in ../elsewhere.";
    let toml = "urdf = '../elsewhere/r.urdf'\n";
    let dir = folder_with(&[("robot.toml", toml), ("README.md", readme)]);
    let error = RobotBundle::load(dir.path()).unwrap_err();
    let BundleError::MissingUrdf {
        manifest,
        urdf,
        readme,
    } = &error
    else {
        panic!("not MissingUrdf: {error}");
    };
    assert_eq!(manifest, &dir.path().join("robot.toml"));
    // Where it belongs, `..` folded: beside the bundle folder.
    let parent = dir.path().canonicalize().unwrap();
    assert_eq!(urdf, &parent.parent().unwrap().join("elsewhere/r.urdf"));
    assert_eq!(
        readme.as_deref(),
        Some(dir.path().join("README.md").as_path())
    );
    let message = error.to_string();
    for needle in [
        "is missing",
        "put the URDF",
        "README.md says where to get them",
    ] {
        assert!(message.contains(needle), "no '{needle}' in: {message}");
    }
    // Without a README, the message says where it belongs and nothing of one.
    let bare = folder_with(&[("robot.toml", toml)]);
    let message = RobotBundle::load(bare.path()).unwrap_err().to_string();
    assert!(
        message.contains("elsewhere/r.urdf") && !message.contains("README"),
        "{message}"
    );
}

#[test]
fn a_robot_fixed_to_the_world_is_refused_naming_the_joint() {
    let world = r#"<robot name="oneleg">
  <link name="world"/>
  <joint name="anchor" type="fixed"><parent link="world"/><child link="base"/></joint>
  <link name="base">"#;
    for joint in ["fixed", "floating"] {
        let urdf = one_leg_urdf(SPHERE)
            .replace("<robot name=\"oneleg\">\n  <link name=\"base\">", world)
            .replace(r#"type="fixed""#, &format!(r#"type="{joint}""#));
        assert!(urdf.contains("anchor"), "the URDF was not rewritten");
        let dir = folder_with(&[("arm.urdf", &urdf)]);
        assert_refused_naming(
            &dir.path().join("arm.urdf"),
            &[
                "joint 'anchor' to link 'base'",
                "fixed to the world",
                "cannot walk",
            ],
        );
    }
}

#[test]
fn a_robot_whose_root_link_has_no_mass_is_refused() {
    let urdf = one_leg_urdf(SPHERE).replacen(r#"<mass value="2.0"/>"#, r#"<mass value="0"/>"#, 1);
    let dir = folder_with(&[("r.urdf", &urdf)]);
    assert_refused_naming(
        dir.path(),
        &["root link 'base' has no mass", "could not walk"],
    );
}

#[test]
fn a_folder_without_a_robot_is_refused() {
    let dir = folder_with(&[("notes.txt", "nothing here")]);
    assert_refused_naming(dir.path(), &["neither robot.toml nor a .urdf"]);
}

#[test]
fn a_malformed_urdf_is_named() {
    let dir = folder_with(&[("broken.urdf", "<robot name='x'><link name='a'>")]);
    assert_refused_naming(&dir.path().join("broken.urdf"), &["broken.urdf"]);
}

#[test]
fn a_joint_to_a_missing_link_is_named() {
    let urdf = one_leg_urdf(SPHERE).replace(r#"<child link="leg"/>"#, r#"<child link="ghost"/>"#);
    let dir = folder_with(&[("r.urdf", &urdf)]);
    assert_refused_naming(dir.path(), &["'ghost'", "'hip'"]);
}

#[test]
fn a_missing_mesh_is_named_with_its_link() {
    let dir = one_leg_with(&mesh("meshes/gone.stl"), &[]);
    assert_refused_naming(dir.path(), &["meshes/gone.stl", "'leg'", "no such file"]);
}

#[test]
fn a_mesh_outside_the_bundle_is_refused_even_if_it_exists() {
    let outside = folder_with(&[("secret.stl", &stl_cube(0.05))]);
    let escape = format!(
        "../{}/secret.stl",
        outside.path().file_name().unwrap().to_string_lossy()
    );
    // The temporary folders are siblings, so the relative path reaches the other one.
    for filename in [escape.as_str(), "../../nothing/here.stl"] {
        let dir = one_leg_with(&mesh(filename), &[]);
        assert_refused_naming(dir.path(), &["outside the bundle folder"]);
    }
}

#[test]
fn an_unreadable_mesh_is_named() {
    let dir = one_leg_with(&mesh("leg.stl"), &[("leg.stl", "this is not an STL file")]);
    assert_refused_naming(dir.path(), &["leg.stl", "'leg'"]);
}

#[test]
fn an_unsupported_mesh_format_is_named() {
    let dir = one_leg_with(&mesh("leg.ply"), &[("leg.ply", "ply")]);
    assert_refused_naming(dir.path(), &["unsupported mesh format 'ply'"]);
}

#[test]
fn a_manifest_naming_an_unknown_joint_is_refused() {
    let manifest =
        "urdf = 'r.urdf'\n[[joint]]\nname = 'elbow'\namplitude = [0, 0.3]\noffset = [0, 0]\n";
    let dir = one_leg_with(SPHERE, &[("robot.toml", manifest)]);
    assert_refused_naming(dir.path(), &["joint 'elbow'", "hip"]);
}

#[test]
fn a_robot_with_no_driven_joint_is_refused() {
    let urdf = one_leg_urdf(SPHERE).replace(r#"type="revolute""#, r#"type="fixed""#);
    let dir = folder_with(&[("r.urdf", &urdf)]);
    let error = RobotBundle::load(dir.path()).unwrap_err();
    assert!(matches!(error, BundleError::Robot(_)), "{error}");
    assert!(error.to_string().contains("no driven joint"), "{error}");
}

#[test]
fn a_bad_manifest_field_is_named_with_its_file() {
    let manifest = "urdf = 'r.urdf'\n[motor]\nstiffness = -1\ndamping = 1\nmax_force = 1\n";
    let dir = one_leg_with(SPHERE, &[("robot.toml", manifest)]);
    assert_refused_naming(dir.path(), &["robot.toml", "motor.stiffness"]);
}

#[test]
fn the_project_robot_loads_from_disk_and_built_in_alike() {
    let on_disk = RobotBundle::load(&trotbot_dir()).unwrap();
    let builtin = RobotBundle::builtin().unwrap();
    assert_eq!(on_disk.manifest, builtin.manifest);
    let model = RobotModel::build(&builtin).unwrap();
    assert_eq!(model.motors.len(), 8);
    assert!((2.0..=8.0).contains(&model.mass()), "mass {}", model.mass());
}

#[test]
fn the_paper_robot_loads_its_meshes_as_hulls() {
    let Some(dir) = paper_robot() else { return };
    let bundle = RobotBundle::load(&dir).unwrap();
    assert_eq!(bundle.meshes().len(), 9);
    let model = RobotModel::build(&bundle).unwrap();
    assert_eq!(hulls(&model), 9);
    assert!(
        model.hull_deviation < 0.01,
        "hulls deviate {} m",
        model.hull_deviation
    );
}

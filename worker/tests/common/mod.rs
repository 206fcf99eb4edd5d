//! Helpers shared by the worker's integration tests: robots written into temporary folders,
//! the project's robot with its example gait, and the paper's robot where it is present
//! (skipped elsewhere, a failure under CI: the e2e tests' own rule, whose file is included).

#![allow(dead_code)] // each test file uses its own subset

/// The e2e tests' skip rule (tests/support/skip.rs), the very file, so both crates share it.
#[path = "../../../tests/support/skip.rs"]
mod skip;

use std::path::{Path, PathBuf};
use trot_worker::{Gait, RobotBundle, RobotModel};

/// A one-leg robot: a box base, a revolute hip to a leg whose collision shape is `leg_geometry`.
pub fn one_leg_urdf(leg_geometry: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="oneleg">
  <link name="base">
    <inertial><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.2 0.2 0.05"/></geometry></collision>
  </link>
  <link name="leg">
    <inertial><mass value="0.2"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 -0.05"/><geometry>{leg_geometry}</geometry></collision>
  </link>
  <joint name="hip" type="revolute">
    <parent link="base"/><child link="leg"/><origin xyz="0 0 -0.03"/>
    <axis xyz="0 1 0"/><limit lower="-0.8" upper="0.6" effort="5" velocity="5"/>
  </joint>
</robot>
"#
    )
}

/// Writes `files` (relative path, contents) under a new temporary folder.
pub fn folder_with(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temporary folder");
    for (path, contents) in files {
        let path = dir.path().join(path);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, contents).unwrap();
    }
    dir
}

/// An ASCII STL cube of side `size` centred on the origin.
pub fn stl_cube(size: f64) -> String {
    let h = size / 2.0;
    let v = |x: f64, y: f64, z: f64| format!("      vertex {} {} {}\n", x * h, y * h, z * h);
    let mut stl = String::from("solid cube\n");
    let faces: [[(f64, f64, f64); 4]; 6] = [
        [
            (-1., -1., -1.),
            (1., -1., -1.),
            (1., 1., -1.),
            (-1., 1., -1.),
        ],
        [(-1., -1., 1.), (1., -1., 1.), (1., 1., 1.), (-1., 1., 1.)],
        [
            (-1., -1., -1.),
            (1., -1., -1.),
            (1., -1., 1.),
            (-1., -1., 1.),
        ],
        [(-1., 1., -1.), (1., 1., -1.), (1., 1., 1.), (-1., 1., 1.)],
        [
            (-1., -1., -1.),
            (-1., 1., -1.),
            (-1., 1., 1.),
            (-1., -1., 1.),
        ],
        [(1., -1., -1.), (1., 1., -1.), (1., 1., 1.), (1., -1., 1.)],
    ];
    for [a, b, c, d] in faces {
        for tri in [[a, b, c], [a, c, d]] {
            stl.push_str("  facet normal 0 0 0\n    outer loop\n");
            for (x, y, z) in tri {
                stl.push_str(&v(x, y, z));
            }
            stl.push_str("    endloop\n  endfacet\n");
        }
    }
    stl.push_str("endsolid cube\n");
    stl
}

/// The corners of a cube of side 2 centred on the origin, in the order the faces index.
const CUBE_CORNERS: [(f64, f64, f64); 8] = [
    (-1., -1., -1.),
    (1., -1., -1.),
    (1., 1., -1.),
    (-1., 1., -1.),
    (-1., -1., 1.),
    (1., -1., 1.),
    (1., 1., 1.),
    (-1., 1., 1.),
];

/// A Wavefront OBJ cube of side `size` centred on the origin.
pub fn obj_cube(size: f64) -> String {
    let h = size / 2.0;
    let mut obj = String::new();
    for (x, y, z) in CUBE_CORNERS {
        obj.push_str(&format!("v {} {} {}\n", x * h, y * h, z * h));
    }
    for f in [
        "1 2 3", "1 3 4", "5 6 7", "5 7 8", "1 2 6", "1 6 5", "4 3 7", "4 7 8", "1 4 8", "1 8 5",
        "2 3 7", "2 7 6",
    ] {
        obj.push_str(&format!("f {f}\n"));
    }
    obj
}

/// The paper's robot bundle in the repository, if `../shared` (outside the repository) is
/// there; otherwise the test skips, saying so (under CI, which has it, it fails).
pub fn paper_robot() -> Option<PathBuf> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let shared = repo.join("../shared/robots/urdf-assembly/urdf-assembly.urdf");
    skip::skip_unless(
        shared.exists(),
        "the paper's robot in ../shared beside the repository",
    )
    .then(|| repo.join("robots/urdf-assembly"))
}

/// The project's own robot bundle folder.
pub fn trotbot_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/trotbot")
}

/// The project's robot, built in.
pub fn trotbot() -> RobotModel {
    RobotModel::build(&RobotBundle::builtin().unwrap()).unwrap()
}

/// The gait a robot bundle ships as `example-gait.json`.
pub fn example_gait(bundle_dir: &Path) -> Gait {
    let text = std::fs::read_to_string(bundle_dir.join("example-gait.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// A COLLADA cube of side `size` centred on the origin, as a minimal exporter writes it.
pub fn dae_cube(size: f64) -> String {
    let h = size / 2.0;
    let mut positions = Vec::new();
    for (x, y, z) in CUBE_CORNERS {
        positions.push(format!("{} {} {}", x * h, y * h, z * h));
    }
    let triangles = "0 1 2 0 2 3 4 5 6 4 6 7 0 1 5 0 5 4 3 2 6 3 6 7 0 3 7 0 7 4 1 2 6 1 6 5";
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="cube" name="cube">
      <mesh>
        <source id="cube-positions">
          <float_array id="cube-positions-array" count="24">{}</float_array>
          <technique_common>
            <accessor source="#cube-positions-array" count="8" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="cube-vertices"><input semantic="POSITION" source="#cube-positions"/></vertices>
        <triangles count="12">
          <input semantic="VERTEX" source="#cube-vertices" offset="0"/>
          <p>{triangles}</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene">
      <node id="cube-node"><instance_geometry url="#cube"/></node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"##,
        positions.join(" ")
    )
}

//! Support for the end-to-end tests: the real `trot` binary, and where the robots are.
//!
//! The binary is built by cargo itself (through escargot) in the same profile as the tests,
//! so `cargo test --release` runs the release build it has just compiled.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The path of the `trot` binary, built once per test process.
pub fn trot_binary() -> &'static Path {
    static BINARY: OnceLock<PathBuf> = OnceLock::new();
    BINARY.get_or_init(|| {
        escargot::CargoBuild::new()
            .package("trot-coordinator")
            .bin("trot")
            .current_release()
            .run()
            .expect("building the trot binary")
            .path()
            .to_path_buf()
    })
}

/// Runs `trot` with `args` from the repository root and returns what it did.
pub fn trot(args: &[&str]) -> Output {
    Command::new(trot_binary())
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("running trot")
}

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate sits in the repository")
        .to_path_buf()
}

/// `robots/urdf-assembly` (relative to the repository root) if the paper's robot is present
/// in `../shared` beside the repository; otherwise says the test is skipped. CI has it.
pub fn paper_robot() -> Option<&'static str> {
    let urdf = repo_root().join("../shared/robots/urdf-assembly/urdf-assembly.urdf");
    if urdf.exists() {
        Some("robots/urdf-assembly")
    } else {
        eprintln!("skipped: needs the paper's robot in ../shared beside the repository");
        None
    }
}

/// Stdout as JSON, or a panic that shows stderr.
pub fn json_of(output: &Output) -> serde_json::Value {
    assert!(
        output.status.success(),
        "trot failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("trot printed JSON")
}

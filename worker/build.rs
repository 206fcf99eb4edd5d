//! Tells the crate the build's identity for its determinism fingerprint (`src/fingerprint.rs`):
//! the target triple, and the rapier version the workspace's Cargo.lock resolved ("unknown"
//! when the crate is built without the workspace's lock file).

fn main() {
    let target = std::env::var("TARGET").unwrap_or_else(|_| "unknown".into());
    println!("cargo:rustc-env=TROT_TARGET={target}");
    let manifest_dir = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_default();
    let lock = std::path::Path::new(&manifest_dir).join("../Cargo.lock");
    println!("cargo:rerun-if-changed={}", lock.display());
    let rapier = std::fs::read_to_string(&lock)
        .ok()
        .and_then(|text| locked_version(&text, "rapier3d"))
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=TROT_RAPIER_VERSION={rapier}");
}

/// The version Cargo.lock gives the package `name`: the `version` line after its `name` line.
fn locked_version(lock: &str, name: &str) -> Option<String> {
    let mut lines = lock.lines();
    lines.find(|line| line.trim() == format!("name = \"{name}\""))?;
    let version = lines.next()?.trim().strip_prefix("version = ")?;
    Some(version.trim_matches('"').to_string())
}

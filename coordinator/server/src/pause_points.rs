//! Test-only pause points: named places where an end-to-end test holds the coordinator to play a
//! race in one chosen order, every time (an extend against a delete of the same run, a cancel
//! against a run's last commit), as `TROT_TEST_PERTURB_FINGERPRINT` is a test-only switch for
//! fingerprints. Off, and free, unless [`DIR_ENV`] names a folder. Then every point reached
//! writes `<point>.reached` there, and a point named in [`PAUSE_ENV`] (comma-separated) waits,
//! after writing it, until the test writes `<point>.go`.

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

/// The folder the points report to and wait in.
pub const DIR_ENV: &str = "TROT_TEST_PAUSE_DIR";
/// The points that wait, comma-separated.
pub const PAUSE_ENV: &str = "TROT_TEST_PAUSE";

/// An extension, its run found succeeded and its robot claimed, before it reopens the run.
pub const EXTEND_CHECKED: &str = "extend-checked";
/// A deletion, holding the bundles' removal guard, before it finds whether its run has ended.
pub const DELETE_LOCKED: &str = "delete-locked";
/// A runner, its run's last round committed, before it ends the run.
pub const LAST_ROUND_COMMITTED: &str = "last-round-committed";
/// A run asked to stop (reported only: a cancel does not wait here).
pub const CANCEL_REQUESTED: &str = "cancel-requested";

struct Switch {
    dir: PathBuf,
    waiting: Vec<String>,
}

fn switch() -> Option<&'static Switch> {
    static SWITCH: OnceLock<Option<Switch>> = OnceLock::new();
    SWITCH
        .get_or_init(|| {
            let dir = PathBuf::from(std::env::var_os(DIR_ENV)?);
            let waiting = std::env::var(PAUSE_ENV).unwrap_or_default();
            let waiting = waiting.split(',').map(|p| p.trim().to_string()).collect();
            Some(Switch { dir, waiting })
        })
        .as_ref()
}

/// Reports that `point` was reached, without waiting there.
pub fn reached(name: &str) {
    if let Some(switch) = switch()
        && let Err(error) = std::fs::write(switch.dir.join(format!("{name}.reached")), b"")
    {
        tracing::warn!(point = name, %error, "test pause point could not report");
    }
}

/// Reports that `point` was reached, and waits there if the test asked it to.
pub async fn point(name: &str) {
    let Some(switch) = switch() else {
        return;
    };
    reached(name);
    if !switch.waiting.iter().any(|w| w == name) {
        return;
    }
    let go = switch.dir.join(format!("{name}.go"));
    tracing::info!(point = name, "paused for a test");
    while !go.exists() {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

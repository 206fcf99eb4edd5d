//! The Python venvs that the `deploy/*/ci-setup.sh` scripts make for the tests that drive
//! Python tools (the Kubernetes manifests' validator, the example gRPC client, the evaluator
//! SDK's workers): where each is; a missing one skips the test ([`super::skip_unless`]: a
//! failure under CI, which runs the setup scripts first).

use std::path::{Path, PathBuf};

/// What a test needs from a venv.
pub struct Venv {
    /// The variable that names the venv's folder instead of the default.
    pub variable: &'static str,
    /// The default folder's name under the user's cache folder (`trot/<folder>`).
    pub folder: &'static str,
    /// The script that makes it, for the messages.
    pub setup: &'static str,
    /// What the venv must hold, for the messages.
    pub holding: &'static str,
}

impl Venv {
    /// The venv deploy/python/ci-setup.sh makes (grpcio, the evaluator SDK, PyBullet), for a
    /// test that needs `holding` from it.
    pub fn python(holding: &'static str) -> Venv {
        Venv {
            variable: "TROT_PYTHON_VENV",
            folder: "python-venv",
            setup: "deploy/python/ci-setup.sh",
            holding,
        }
    }

    /// The venv's folder if `ready` says it holds what the test needs, or `None` once the test
    /// skips ([`super::skip_unless`]; under CI a missing venv fails the test instead).
    pub fn find(&self, ready: impl Fn(&Path) -> bool) -> Option<PathBuf> {
        let venv = std::env::var_os(self.variable)
            .map(PathBuf::from)
            .unwrap_or_else(|| {
                dirs::cache_dir()
                    .expect("a cache folder")
                    .join("trot")
                    .join(self.folder)
            });
        let found = super::skip_unless(
            ready(&venv),
            format_args!(
                "a venv with {} in {} ({} makes it)",
                self.holding,
                venv.display(),
                self.setup
            ),
        );
        found.then_some(venv)
    }
}

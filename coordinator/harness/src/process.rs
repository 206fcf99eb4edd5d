//! A child process the harness started, coordinator or worker: killed when dropped, and
//! signalled, killed and waited for with [`HarnessError`]s that name it.

use crate::{HarnessError, Signal};
use std::process::{ExitStatus, Stdio};
use tokio::process::{Child, Command};

#[derive(Debug)]
pub(crate) struct Process {
    child: Child,
    /// How its errors name it ("the coordinator", "worker w1").
    name: String,
}

impl Process {
    /// Spawns `command` with its stdin and stdout closed, to be killed when dropped. `starting`
    /// says what did not start if it cannot be spawned; `name` names it from then on.
    pub fn spawn(
        command: &mut Command,
        starting: String,
        name: String,
    ) -> Result<Process, HarnessError> {
        let child = command
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .kill_on_drop(true)
            .spawn()
            .map_err(|source| HarnessError::Spawn {
                what: starting,
                source,
            })?;
        Ok(Process { child, name })
    }

    pub fn child_mut(&mut self) -> &mut Child {
        &mut self.child
    }

    /// Its process id, until it has been waited for.
    pub fn pid(&self) -> Option<u32> {
        self.child.id()
    }

    /// Sends it `signal`; refused once it has exited.
    pub fn send(&self, signal: Signal) -> Result<(), HarnessError> {
        let failed = |source| HarnessError::Signal {
            signal,
            what: self.name.clone(),
            source,
        };
        let pid = self
            .pid()
            .ok_or_else(|| failed(std::io::Error::other("it has exited")))?;
        signal.send(pid).map_err(failed)
    }

    /// SIGKILLs it, unless it has exited already, and waits until it is gone.
    pub async fn kill(&mut self) -> Result<(), HarnessError> {
        let outcome = self.child.kill().await;
        outcome.map_err(|source| self.wait_failed(source))
    }

    /// Waits for it to exit.
    pub async fn wait(&mut self) -> Result<ExitStatus, HarnessError> {
        let outcome = self.child.wait().await;
        outcome.map_err(|source| self.wait_failed(source))
    }

    fn wait_failed(&self, source: std::io::Error) -> HarnessError {
        HarnessError::Wait {
            what: self.name.clone(),
            source,
        }
    }
}

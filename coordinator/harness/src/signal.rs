//! The signals the harness sends to its processes, for the faults the tests and benches
//! inject: SIGKILL (a crash), SIGTERM (a clean stop), SIGUSR1 (the stop Slurm sends before a
//! time limit), SIGSTOP and SIGCONT (a hang and its end).

use std::fmt;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    Kill,
    Term,
    Usr1,
    Stop,
    Cont,
}

impl Signal {
    /// Sends this signal to process `pid`.
    pub fn send(self, pid: u32) -> std::io::Result<()> {
        let pid = i32::try_from(pid)
            .ok()
            .and_then(rustix::process::Pid::from_raw)
            .ok_or_else(|| std::io::Error::other(format!("{pid} is not a process id")))?;
        let signal = match self {
            Signal::Kill => rustix::process::Signal::KILL,
            Signal::Term => rustix::process::Signal::TERM,
            Signal::Usr1 => rustix::process::Signal::USR1,
            Signal::Stop => rustix::process::Signal::STOP,
            Signal::Cont => rustix::process::Signal::CONT,
        };
        rustix::process::kill_process(pid, signal)?;
        Ok(())
    }
}

impl fmt::Display for Signal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Signal::Kill => "SIGKILL",
            Signal::Term => "SIGTERM",
            Signal::Usr1 => "SIGUSR1",
            Signal::Stop => "SIGSTOP",
            Signal::Cont => "SIGCONT",
        })
    }
}

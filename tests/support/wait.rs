//! Bounded waits for the tests: a condition polled until it holds, a future (a stream's next
//! message) until it is ready, a child process until it exits; each fails the test, saying
//! what it waited for, once its deadline has passed.

use std::io::Read;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// How often the tests look again while they wait for a condition.
const POLL: Duration = Duration::from_millis(20);

/// Polls `found` until it gives a value and returns it; fails the test, naming `what` it was
/// waiting for, once `timeout` has passed.
pub fn wait_for<T>(what: &str, timeout: Duration, mut found: impl FnMut() -> Option<T>) -> T {
    let started = Instant::now();
    loop {
        if let Some(value) = found() {
            return value;
        }
        assert!(
            started.elapsed() < timeout,
            "gave up after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(POLL);
    }
}

/// Polls `condition` until it holds; fails the test, naming `what`, once `timeout` has passed.
pub fn wait_until(what: &str, timeout: Duration, mut condition: impl FnMut() -> bool) {
    wait_for(what, timeout, || condition().then_some(()))
}

/// Awaits `future`; fails the test, naming `what` it was waiting for, once `timeout` has passed.
pub async fn within<T>(what: &str, timeout: Duration, future: impl Future<Output = T>) -> T {
    tokio::time::timeout(timeout, future)
        .await
        .unwrap_or_else(|_| panic!("gave up after {timeout:?} waiting for {what}"))
}

/// Waits for `child` to exit and returns what it printed (its stdout and stderr, when piped).
/// One still running after `timeout` is killed and fails the test, naming `what` it is and
/// showing its stderr so far.
pub fn finish_within(mut child: Child, what: &str, timeout: Duration) -> Output {
    let stdout = Drained::start(child.stdout.take());
    let stderr = Drained::start(child.stderr.take());
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("waiting for a child process") {
            break status;
        }
        if started.elapsed() >= timeout {
            child.kill().ok();
            child.wait().ok();
            panic!(
                "{what} still running after {timeout:?}; its stderr: {}",
                String::from_utf8_lossy(&stderr.bytes())
            );
        }
        std::thread::sleep(POLL);
    };
    Output {
        status,
        stdout: stdout.finish(),
        stderr: stderr.finish(),
    }
}

/// Runs `command` to its end, capturing its output, as [`finish_within`] waits for it: for a
/// command that must be refused, which would otherwise hang the test by serving.
pub fn output_within(command: &mut Command, what: &str, timeout: Duration) -> Output {
    let child = command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("starting {what}: {e}"));
    finish_within(child, what, timeout)
}

/// A child's output stream, read to its end by a thread of its own.
struct Drained {
    bytes: std::sync::Arc<std::sync::Mutex<Vec<u8>>>,
    reader: std::thread::JoinHandle<()>,
}

impl Drained {
    /// How long the rest of an exited child's output may take to arrive (a process it left
    /// behind may hold the stream open).
    const PATIENCE: Duration = Duration::from_secs(5);

    fn start(stream: Option<impl Read + Send + 'static>) -> Drained {
        let bytes = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let sink = bytes.clone();
        let reader = std::thread::spawn(move || {
            let Some(mut stream) = stream else { return };
            let mut chunk = [0; 4096];
            while let Ok(n @ 1..) = stream.read(&mut chunk) {
                sink.lock().unwrap().extend_from_slice(&chunk[..n]);
            }
        });
        Drained { bytes, reader }
    }

    fn bytes(&self) -> Vec<u8> {
        self.bytes.lock().unwrap().clone()
    }

    /// What was read once the stream ended, or after [`Drained::PATIENCE`] at most.
    fn finish(self) -> Vec<u8> {
        let started = Instant::now();
        while !self.reader.is_finished() && started.elapsed() < Drained::PATIENCE {
            std::thread::sleep(POLL);
        }
        self.bytes()
    }
}

//! The last lines a process logged: its stderr is drained (so that it never blocks on a full
//! pipe) and its last [`KEPT_LINES`] lines kept, to explain a coordinator that exited before
//! it was ready.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, AsyncRead, BufReader};
use tokio::sync::watch;

/// Lines kept: enough for an error and its context.
pub const KEPT_LINES: usize = 40;

/// How long [`LogTail::final_text`] waits for the rest of an exited process's log.
const DRAIN_PATIENCE: Duration = Duration::from_secs(2);

#[derive(Debug, Clone, Default)]
pub struct LogTail {
    lines: Arc<Mutex<VecDeque<String>>>,
    /// Turns true once the stream has ended; `None`: nothing is followed.
    drained: Option<watch::Receiver<bool>>,
}

impl LogTail {
    /// Drains `stream` in a task of its own, keeping its last lines.
    pub fn follow(stream: impl AsyncRead + Unpin + Send + 'static) -> LogTail {
        let lines = Arc::new(Mutex::new(VecDeque::new()));
        let (ended, drained) = watch::channel(false);
        let kept = lines.clone();
        tokio::spawn(async move {
            let mut reader = BufReader::new(stream).lines();
            while let Ok(Some(line)) = reader.next_line().await {
                let mut kept = kept.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
                if kept.len() == KEPT_LINES {
                    kept.pop_front();
                }
                kept.push_back(line);
            }
            ended.send_replace(true);
        });
        LogTail {
            lines,
            drained: Some(drained),
        }
    }

    /// The lines kept so far, one per line.
    pub fn text(&self) -> String {
        let kept = self
            .lines
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        kept.iter()
            .map(String::as_str)
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// The lines kept once the stream has ended (a process that exited has little left to
    /// say; [`DRAIN_PATIENCE`] at most is given to it).
    pub async fn final_text(&self) -> String {
        if let Some(drained) = &self.drained {
            let mut drained = drained.clone();
            tokio::time::timeout(DRAIN_PATIENCE, drained.wait_for(|ended| *ended))
                .await
                .ok();
        }
        self.text()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn only_the_last_lines_are_kept() {
        let text: String = (0..KEPT_LINES + 5).map(|i| format!("line {i}\n")).collect();
        let tail = LogTail::follow(std::io::Cursor::new(text.into_bytes()));
        let kept = tail.final_text().await;
        assert!(kept.starts_with("line 5\n"), "{kept}");
        assert!(
            kept.ends_with(&format!("line {}", KEPT_LINES + 4)),
            "{kept}"
        );
        assert_eq!(kept.lines().count(), KEPT_LINES);
    }
}

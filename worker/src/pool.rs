//! The worker's simulation threads: one OS thread per slot, taking tasks from one queue.
//!
//! Episodes run here, never on the async runtime, so the connection to the coordinator (and
//! its heartbeats) stays responsive while every core simulates. Each task is handed in with
//! its robot's model (or why the model could not be had) and the [`Session`] it came from;
//! every task gets exactly one result, sent to its session: the episode's outcome, or an error
//! saying whose fault it was. An episode that runs past the worker's wall-clock cap
//! (`--episode-timeout`) is stopped and counted as the worker's fault. A panicking episode
//! fails its task and leaves its thread running.
//!
//! Cancellations belong to the session that received them: task ids are only unique within a
//! coordinator's lifetime, so a new connection starts with none.

use crate::bundle_cache::BundleFetchError;
use crate::episode::EpisodeError;
use crate::gait::Gait;
use crate::metrics::WorkerMetrics;
use crate::model::RobotModel;
use crate::robust::{MAX_CONDITIONS, run_conditions};
use crate::terrain::Condition;
use crate::wire::settings_and_terrain;
use std::collections::HashSet;
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;
use tokio::sync::mpsc as async_mpsc;
use trot_proto::{self as proto, task_result};

/// Where a task's result goes: the connection it came from.
pub(crate) type ResultSender = async_mpsc::UnboundedSender<proto::TaskResult>;

/// One connection's share of the pool: where its tasks' results go, and which of its tasks
/// its coordinator cancelled. Dropped with the connection (and its last queued task), so its
/// cancellations are forgotten when the session ends.
#[derive(Clone)]
pub(crate) struct Session {
    reply: ResultSender,
    /// Tasks whose run was cancelled: skipped if they have not started.
    cancelled: Arc<Mutex<HashSet<u64>>>,
}

impl Session {
    pub(crate) fn new(reply: ResultSender) -> Session {
        Session {
            reply,
            cancelled: Arc::default(),
        }
    }

    /// Marks tasks of this session as cancelled: those not started yet are skipped.
    pub(crate) fn cancel(&self, task_ids: &[u64]) {
        self.cancelled
            .lock()
            .expect("cancelled set")
            .extend(task_ids.iter().copied());
    }

    /// Whether `task_id` was cancelled; forgets it, as each id is run once.
    fn take_cancelled(&self, task_id: u64) -> bool {
        self.cancelled
            .lock()
            .expect("cancelled set")
            .remove(&task_id)
    }
}

/// A task waiting for a thread.
struct Job {
    task: proto::Task,
    model: Result<Arc<RobotModel>, BundleFetchError>,
    session: Session,
    /// The task's span, entered while it is simulated.
    span: tracing::Span,
}

/// `slots` OS threads taking episodes from one queue.
pub(crate) struct SimulationPool {
    jobs: mpsc::Sender<Job>,
}

impl SimulationPool {
    /// Starts `threads` simulation threads, each episode capped at `episode_timeout` of wall
    /// time and counted in `metrics`; they end when the pool is dropped.
    pub(crate) fn start(
        threads: usize,
        episode_timeout: Duration,
        metrics: Arc<WorkerMetrics>,
    ) -> std::io::Result<SimulationPool> {
        let (jobs, queue) = mpsc::channel::<Job>();
        let queue = Arc::new(Mutex::new(queue));
        for i in 0..threads {
            let queue = queue.clone();
            let metrics = metrics.clone();
            std::thread::Builder::new()
                .name(format!("trot-sim-{i}"))
                .spawn(move || {
                    loop {
                        // The queue's lock is released before the job runs.
                        let next = queue.lock().expect("job queue").recv();
                        let Ok(job) = next else { return };
                        let _in_task = job.span.enter();
                        let skip = job.session.take_cancelled(job.task.task_id);
                        let result = match skip {
                            true => run_job(&job, true, episode_timeout),
                            false => metrics.episode(|| run_job(&job, false, episode_timeout)),
                        };
                        match &result.result {
                            Some(task_result::Result::Outcome(o)) => {
                                tracing::debug!(
                                    fitness = o.fitness,
                                    wall_s = o.wall_time_s,
                                    "evaluated"
                                );
                            }
                            Some(task_result::Result::Error(e)) => {
                                tracing::debug!(worker_fault = result.worker_fault, "failed: {e}");
                            }
                            None => {}
                        }
                        job.session.reply.send(result).ok();
                    }
                })?;
        }
        Ok(SimulationPool { jobs })
    }

    /// Queues `task` of `session`; its result is sent to that session.
    pub(crate) fn submit(
        &self,
        task: proto::Task,
        model: Result<Arc<RobotModel>, BundleFetchError>,
        session: &Session,
        span: tracing::Span,
    ) {
        let session = session.clone();
        self.jobs
            .send(Job {
                task,
                model,
                session,
                span,
            })
            .ok();
    }
}

/// The result of one job, on its simulation thread: skipped if cancelled, and a panic caught.
fn run_job(job: &Job, cancelled: bool, episode_timeout: Duration) -> proto::TaskResult {
    let task_id = job.task.task_id;
    if cancelled {
        return failure(task_id, "cancelled".into(), false);
    }
    let run = std::panic::AssertUnwindSafe(|| simulate(job, episode_timeout));
    std::panic::catch_unwind(run)
        .unwrap_or_else(|_| failure(task_id, "the simulation panicked".into(), true))
}

/// Simulates one task; a failure of any kind becomes the task's error, never a fitness. An
/// episode past `episode_timeout` is this worker's fault (its speed is not the candidate's),
/// so the task goes to another worker and the run's results stay those of its twin.
fn simulate(job: &Job, episode_timeout: Duration) -> proto::TaskResult {
    let task = &job.task;
    let model = match &job.model {
        Err(error) => return failure(task.task_id, error.to_string(), true),
        Ok(model) => model,
    };
    let gait: Gait = task.gait.clone().unwrap_or_default().into();
    let (settings, terrain) = match settings_and_terrain(&task.settings.unwrap_or_default()) {
        Ok(both) => both,
        Err(error) => return failure(task.task_id, error.to_string(), false),
    };
    if task.conditions.len() > MAX_CONDITIONS {
        let error = format!(
            "{} conditions: a task carries at most {MAX_CONDITIONS}",
            task.conditions.len()
        );
        return failure(task.task_id, error, false);
    }
    let conditions: Vec<Condition> = task.conditions.iter().map(Condition::from).collect();
    let limit = Some(episode_timeout);
    match run_conditions(model, &gait, &settings, terrain, &conditions, limit) {
        Ok(outcome) if outcome.fitness.is_finite() => proto::TaskResult {
            task_id: task.task_id,
            result: Some(proto::task_result::Result::Outcome(outcome.into())),
            worker_fault: false,
        },
        Ok(outcome) => failure(
            task.task_id,
            format!("non-finite fitness {}", outcome.fitness),
            false,
        ),
        Err(error @ EpisodeError::WallClock { .. }) => failure(
            task.task_id,
            format!("{error}: this worker's --episode-timeout"),
            true,
        ),
        Err(error) => failure(task.task_id, error.to_string(), false),
    }
}

/// A failed task: the candidate's fault (it diverged) or, if `worker_fault`, this worker's.
fn failure(task_id: u64, error: String, worker_fault: bool) -> proto::TaskResult {
    proto::TaskResult {
        task_id,
        result: Some(proto::task_result::Result::Error(error)),
        worker_fault,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bundle_error::BundleError;

    fn task(task_id: u64) -> proto::Task {
        proto::Task {
            task_id,
            ..Default::default()
        }
    }

    fn error_of(result: &proto::TaskResult) -> &str {
        match &result.result {
            Some(proto::task_result::Result::Error(error)) => error,
            other => panic!("expected an error, got {other:?}"),
        }
    }

    #[test]
    fn a_task_without_its_model_fails_as_the_worker_s_fault_with_the_reason() {
        let pool =
            SimulationPool::start(1, Duration::MAX, Arc::new(WorkerMetrics::new(1))).unwrap();
        let (reply, mut results) = async_mpsc::unbounded_channel();
        let missing = BundleError::Robot("the robot has no collision shape to stand on".into());
        pool.submit(
            task(7),
            Err(missing.into()),
            &Session::new(reply),
            tracing::Span::none(),
        );
        let result = results.blocking_recv().unwrap();
        assert_eq!(result.task_id, 7);
        assert!(result.worker_fault);
        assert_eq!(
            error_of(&result),
            "the robot has no collision shape to stand on"
        );
    }

    #[test]
    fn a_cancelled_task_is_skipped_and_not_the_worker_s_fault() {
        let pool =
            SimulationPool::start(1, Duration::MAX, Arc::new(WorkerMetrics::new(1))).unwrap();
        let (reply, mut results) = async_mpsc::unbounded_channel();
        let session = Session::new(reply);
        session.cancel(&[3]);
        // Even without its model: a cancelled task is not looked at.
        let missing = BundleError::Robot("no model".into());
        pool.submit(
            task(3),
            Err(missing.into()),
            &session,
            tracing::Span::none(),
        );
        let result = results.blocking_recv().unwrap();
        assert!(!result.worker_fault);
        assert_eq!(error_of(&result), "cancelled");
    }

    #[test]
    fn a_new_session_does_not_inherit_an_old_session_s_cancellations() {
        let pool =
            SimulationPool::start(1, Duration::MAX, Arc::new(WorkerMetrics::new(1))).unwrap();
        let (old_reply, _old_results) = async_mpsc::unbounded_channel();
        Session::new(old_reply).cancel(&[5]);
        let (reply, mut results) = async_mpsc::unbounded_channel();
        let missing = BundleError::Robot("no model".into());
        pool.submit(
            task(5),
            Err(missing.into()),
            &Session::new(reply),
            tracing::Span::none(),
        );
        let result = results.blocking_recv().unwrap();
        assert_eq!(error_of(&result), "no model", "skipped as cancelled");
    }
}

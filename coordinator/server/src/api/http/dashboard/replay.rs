//! The best gait of a run shown moving: the coordinator records the episode of the run's best
//! gait with [`trot_worker::trace::record`] (the trace `trot render` draws: side-view frames
//! and every joint's commanded and measured angle) and the page replays it.
//!
//! Cost, bounded: a recording is one episode of the run's settings (about what one worker
//! slot spends on one candidate), made on demand when a page asks for the replay of a run,
//! in `spawn_blocking`, one at a time ([`Replays`] holds a single permit), and cached for the
//! last [`CACHED`] (run, best gait) pairs: a page asks again only when the run's best
//! changed, so a run costs one recording per improvement that someone looked at. Frames are
//! [`FRAMES_PER_SECOND`] of the measured window, at most [`MAX_FRAMES`]; joint angles
//! [`SAMPLES_PER_SECOND`].
//!
//! Only runs the coordinator's own simulator evaluates are replayed ([`Evaluator`]): a run
//! that requires another simulator or a physical robot, or one pinned to workers of another
//! build, is evaluated otherwise, and a replay by this one would show a walk that was not the
//! one scored, so it shows "no replay" with the reason instead.

use crate::coordinator::Coordinator;
use crate::storage::bundles::Unavailable;
use serde::Serialize;
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use tokio::sync::Semaphore;
use trot_proto as proto;
use trot_worker::terrain::TerrainError;
use trot_worker::trace::{Trace, record};
use trot_worker::{EpisodeError, EpisodeSettings, Gait};

/// Replays kept in memory, the most recent first out last.
pub const CACHED: usize = 8;
/// Side-view frames per second of the measured window.
pub const FRAMES_PER_SECOND: f64 = 20.0;
/// Most frames of one replay (a 12 s window at 20 per second).
pub const MAX_FRAMES: usize = 241;
/// Joint-angle samples per second of the measured window.
pub const SAMPLES_PER_SECOND: f64 = 50.0;

/// What evaluates a run's candidates, as far as the coordinator can tell.
#[derive(Debug, Clone, PartialEq)]
pub enum Evaluator {
    /// Workers of this coordinator's own build: rapier, as compiled into this binary, which
    /// reproduces their episodes bit for bit.
    ThisBuild,
    /// Workers of another determinism fingerprint (the run's pin).
    OtherBuild(String),
    /// Workers of another simulator or a physical robot: what the run requires.
    OtherSimulator(String),
}

impl Evaluator {
    pub fn of(spec: &proto::RunSpec, own: &str) -> Evaluator {
        if !crate::spec::bit_identical(spec) {
            return Evaluator::OtherSimulator(crate::spec::requirements(spec).to_string());
        }
        match spec.worker_fingerprint.as_str() {
            "" => Evaluator::ThisBuild,
            pinned if pinned == own => Evaluator::ThisBuild,
            pinned => Evaluator::OtherBuild(pinned.to_string()),
        }
    }
}

/// Why a replay could not be recorded.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("the run's robot: {0}")]
    Robot(#[from] Unavailable),
    #[error("recording the best gait's episode: {0}")]
    Episode(#[from] EpisodeError),
    #[error("the run's terrain: {0}")]
    Terrain(#[from] TerrainError),
    #[error("the recording was interrupted: {0}")]
    Interrupted(#[from] tokio::task::JoinError),
}

/// What the replay endpoint answers: the trace, or why there is none.
#[derive(Debug, Serialize)]
pub struct ReplayView {
    pub available: bool,
    /// Why there is no replay (empty when there is one).
    pub reason: String,
    /// The run's best fitness when its best gait was read.
    pub best_fitness: f64,
    pub trace: Option<Trace>,
}

/// The recordings made, and the one permit to make one.
pub struct Replays {
    cache: Mutex<VecDeque<(Key, Arc<String>)>>,
    recording: Semaphore,
}

/// A recording's inputs, bit for bit: the run, its gait and its episode settings.
#[derive(Debug, Clone, PartialEq)]
struct Key {
    run: String,
    bits: Vec<u64>,
}

impl Key {
    fn of(run: &str, gait: &Gait, settings: &EpisodeSettings) -> Key {
        let mut bits: Vec<u64> = gait.to_vector().iter().map(|v| v.to_bits()).collect();
        bits.extend([settings.duration, settings.settle, settings.step_hz].map(f64::to_bits));
        Key {
            run: run.to_string(),
            bits,
        }
    }
}

impl Default for Replays {
    fn default() -> Self {
        Replays {
            cache: Mutex::new(VecDeque::new()),
            recording: Semaphore::new(1),
        }
    }
}

impl Replays {
    /// The replay of `run`'s best gait as JSON: from the cache, or recorded now, on the run's
    /// terrain under the first condition that scored it ([`crate::search::conditions::scene_of_best`]:
    /// `run` whole, with its rounds).
    pub async fn of(
        &self,
        coordinator: &Arc<Coordinator>,
        run: &proto::Run,
    ) -> Result<Arc<String>, ReplayError> {
        let spec = run.spec.clone().unwrap_or_default();
        let unavailable = |reason: String| {
            Arc::new(to_json(&ReplayView {
                available: false,
                reason,
                best_fitness: run.best_fitness,
                trace: None,
            }))
        };
        match Evaluator::of(&spec, coordinator.fingerprint.as_str()) {
            Evaluator::ThisBuild => {}
            Evaluator::OtherBuild(fingerprint) => {
                return Ok(unavailable(format!(
                    "no replay: this run is evaluated by workers of build {fingerprint}, not \
                     this coordinator's ({}), whose simulator may differ",
                    coordinator.fingerprint
                )));
            }
            Evaluator::OtherSimulator(requires) => {
                return Ok(unavailable(format!(
                    "no replay: this run is evaluated by workers offering {requires}, not by \
                     this coordinator's simulator (rapier)"
                )));
            }
        }
        let Some(gait) = run
            .best_gait
            .clone()
            .filter(|_| run.best_fitness.is_finite())
        else {
            return Ok(unavailable(
                "no replay yet: the run's initial gait has not been evaluated".into(),
            ));
        };
        let gait = Gait::from(gait);
        let (settings, scene) = crate::search::conditions::scene_of_best(run)?;
        let key = Key::of(&run.id, &gait, &settings);
        if let Some(json) = self.cached(&key) {
            return Ok(json);
        }
        let _permit = self.recording.acquire().await.expect("never closed");
        if let Some(json) = self.cached(&key) {
            return Ok(json);
        }
        let coordinator = coordinator.clone();
        let hash = run.bundle_hash.clone();
        let trace = tokio::task::spawn_blocking(move || -> Result<Trace, ReplayError> {
            let model = coordinator.bundles.model(&hash)?;
            let window_steps = settings.window_steps();
            let frames = ((settings.duration * FRAMES_PER_SECOND).ceil() as usize + 1)
                .min(MAX_FRAMES)
                .min(window_steps as usize + 1);
            let trace = record(&model, &gait, &settings, &scene, frames, SAMPLES_PER_SECOND)?;
            Ok(rounded(trace))
        })
        .await??;
        let json = Arc::new(to_json(&ReplayView {
            available: true,
            reason: String::new(),
            best_fitness: run.best_fitness,
            trace: Some(trace),
        }));
        let mut cache = self.cache.lock().expect("replay cache");
        cache.retain(|(k, _)| k.run != key.run);
        cache.push_front((key, json.clone()));
        cache.truncate(CACHED);
        Ok(json)
    }

    fn cached(&self, key: &Key) -> Option<Arc<String>> {
        let cache = self.cache.lock().expect("replay cache");
        cache.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone())
    }
}

/// `trace` with its times, points and angles rounded to what a page can show (0.1 ms,
/// 0.1 mm, 0.01 degree), which makes its JSON 40% shorter (3.4 MB to 2.0 MB for 10 s of
/// trotbot); its fitness is kept exact, to be compared with the run's best bit for bit.
fn rounded(mut trace: Trace) -> Trace {
    let to = |step: f64| move |v: &mut f64| *v = (*v / step).round() * step;
    let (seconds, metres, degrees) = (to(1e-4), to(1e-4), to(1e-2));
    trace.times.iter_mut().for_each(seconds);
    for angles in trace
        .target_deg
        .iter_mut()
        .chain(trace.actual_deg.iter_mut())
    {
        angles.iter_mut().for_each(degrees);
    }
    for frame in &mut trace.frames {
        seconds(&mut frame.time);
        frame.base.iter_mut().for_each(metres);
        frame
            .outlines
            .iter_mut()
            .flatten()
            .flatten()
            .for_each(metres);
    }
    trace
}

fn to_json(view: &ReplayView) -> String {
    serde_json::to_string(view).expect("a replay serializes (non-finite numbers become null)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_runs_of_this_build_are_replayed() {
        let spec = |pin: &str| proto::RunSpec {
            worker_fingerprint: pin.into(),
            ..Default::default()
        };
        assert_eq!(Evaluator::of(&spec(""), "aa"), Evaluator::ThisBuild);
        assert_eq!(Evaluator::of(&spec("aa"), "aa"), Evaluator::ThisBuild);
        assert_eq!(
            Evaluator::of(&spec("bb"), "aa"),
            Evaluator::OtherBuild("bb".into())
        );
        let bullet = proto::RunSpec {
            requires: vec!["simulator=pybullet".into()],
            ..Default::default()
        };
        assert_eq!(
            Evaluator::of(&bullet, "aa"),
            Evaluator::OtherSimulator("simulator=pybullet".into())
        );
    }

    #[test]
    fn a_replay_rounds_what_it_draws_and_keeps_the_fitness_exact() {
        let trace = Trace {
            robot: "r".into(),
            joints: vec!["j".into()],
            times: vec![0.123456],
            target_deg: vec![vec![12.34567]],
            actual_deg: vec![vec![-0.004]],
            frames: vec![trot_worker::trace::Frame {
                time: 0.123456,
                outlines: vec![vec![[0.123456, 1.0]]],
                base: [0.5, 0.000049],
            }],
            fitness: 0.123456789,
        };
        let shown = rounded(trace);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(shown.times[0], 0.1235), "{:?}", shown.times);
        assert!(close(shown.target_deg[0][0], 12.35));
        assert!(close(shown.actual_deg[0][0], 0.0));
        assert!(close(shown.frames[0].outlines[0][0][0], 0.1235));
        assert!(close(shown.frames[0].base[1], 0.0));
        assert_eq!(shown.fitness, 0.123456789);
    }
}

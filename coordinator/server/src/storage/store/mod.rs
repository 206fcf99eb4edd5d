//! The coordinator's store: one SQLite file (`DATA/trot.sqlite`, WAL mode) that holds every
//! run, every committed round and every evaluation, so that a coordinator killed at any
//! moment resumes its runs from their last committed round. A round is committed in one
//! transaction. docs/store.md describes the schema for sqlite3 and pandas users.
//!
//! A round's best gait is stored as JSON (exact: serde_json prints and parses f64 losslessly),
//! each evaluation's gait as its vector of little-endian f64s ([`gait_blob`]: a row per
//! evaluation is the store's hot path, and nothing in trot reads it back); specs as their
//! protobuf bytes, which is what the coordinator reads back, and so is a round's strategy
//! state (NULL for the hill-climber, which has none). The schema's versions are
//! [`migrations`]; deleting runs and studies is [`removal`], copies are [`backup`]; a physical
//! run's trials, each stored as it changes, are [`trials`].

pub mod backup;
mod checkpointer;
mod migrations;
mod removal;
mod trials;
mod uploads;

pub use trials::trial_id;

pub use uploads::{BundleUsers, UploadPage};

use checkpointer::Checkpointer;
use prost::Message;
use rusqlite::{Connection, OptionalExtension, params};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use trot_proto::{self as proto, RunState};
use trot_worker::Gait;

/// Why the store could not be opened, read or written.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error(transparent)]
    Sqlite(#[from] rusqlite::Error),
    #[error(
        "{} is read-only for this user: the coordinator must write its rounds there",
        path.display()
    )]
    ReadOnly { path: PathBuf },
    /// A store written by a newer trot, whose schema this one does not know.
    #[error("{} has schema version {version}; this trot knows up to {known}", path.display())]
    Newer {
        path: PathBuf,
        version: usize,
        known: usize,
    },
    /// A stored spec that does not decode.
    #[error(transparent)]
    Decode(#[from] prost::DecodeError),
    /// A gait that does not convert to or from its stored JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    #[error("starting the store's checkpoint thread: {0}")]
    Thread(std::io::Error),
    /// A change to a run the store does not hold (deleted meanwhile).
    #[error("the store holds no run {0}")]
    NoSuchRun(String),
}

/// One evaluation as committed with its round, borrowed from the round's results.
pub struct EvaluationRow<'a> {
    pub candidate: u32,
    pub gait: &'a Gait,
    pub result: &'a Result<proto::Outcome, String>,
    pub worker: &'a str,
    /// For a verified run: the other workers whose answers agreed with `worker`'s.
    pub confirmed_by: &'a [String],
    pub waited_s: f64,
    /// Times the task was issued before this result.
    pub attempts: u32,
}

/// A study as the coordinator keeps and stores it (the run states of its members are read from
/// their runs): its spec (configurations labelled and completed) and
/// its runs in (configuration, seed index) order.
pub struct StudyRecord {
    pub id: String,
    pub spec: proto::StudySpec,
    pub bundle_hash: String,
    pub runs: Vec<Member>,
}

/// One run of a study: its configuration and seed index.
#[derive(Clone)]
pub struct Member {
    pub run_id: String,
    pub config: u32,
    pub seed_index: u32,
}

pub struct Store {
    connection: Mutex<Connection>,
    /// Folds the write-ahead log into the file, off the commit path; held for its drop.
    _checkpointer: Checkpointer,
}

fn state_on_disk(state: RunState) -> &'static str {
    state.as_str_name()
}

fn now_unix() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

fn insert_run(connection: &Connection, run: &proto::Run) -> rusqlite::Result<()> {
    let spec = run.spec.clone().unwrap_or_default();
    connection.execute(
        "INSERT INTO runs (id, created_unix, robot, bundle_hash, evaluations, candidates, seed,
                           total_rounds, state, spec)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
        params![
            run.id,
            now_unix(),
            spec.robot,
            run.bundle_hash,
            spec.evaluations as i64,
            spec.candidates,
            spec.seed() as i64,
            run.total_rounds,
            state_on_disk(run.state()),
            spec.encode_to_vec(),
        ],
    )?;
    Ok(())
}

impl Store {
    /// Opens (or creates) the store at `path` and brings its schema up to date.
    pub fn open(path: &Path) -> Result<Store, StoreError> {
        let connection = Connection::open(path)?;
        if connection.is_readonly(rusqlite::MAIN_DB)? {
            return Err(StoreError::ReadOnly {
                path: path.to_path_buf(),
            });
        }
        connection.pragma_update(None, "journal_mode", "WAL")?;
        connection.pragma_update(None, "synchronous", "NORMAL")?;
        connection.pragma_update(None, "foreign_keys", "ON")?;
        migrations::migrate(&connection, path)?;
        connection.pragma_update(None, "wal_autocheckpoint", checkpointer::BACKSTOP_PAGES)?;
        let checkpointer = Checkpointer::start(path, checkpointer::INTERVAL)?;
        Ok(Store {
            connection: Mutex::new(connection),
            _checkpointer: checkpointer,
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Connection> {
        self.connection.lock().expect("store connection")
    }

    pub fn insert_run(&self, run: &proto::Run) -> Result<(), StoreError> {
        Ok(insert_run(&self.lock(), run)?)
    }

    /// Records a study and all its runs, all or nothing.
    pub fn insert_study(&self, study: &StudyRecord, runs: &[proto::Run]) -> Result<(), StoreError> {
        let mut connection = self.lock();
        let tx = connection.transaction()?;
        tx.execute(
            "INSERT INTO studies VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            params![
                study.id,
                now_unix(),
                study.spec.name,
                study.spec.kind().as_str_name(),
                study.bundle_hash,
                study.spec.encode_to_vec(),
            ],
        )?;
        for run in runs {
            insert_run(&tx, run)?;
        }
        for member in &study.runs {
            tx.execute(
                "INSERT INTO study_runs VALUES (?1, ?2, ?3, ?4)",
                params![study.id, member.run_id, member.config, member.seed_index],
            )?;
        }
        Ok(tx.commit()?)
    }

    /// Every study, in creation order.
    pub fn load_studies(&self) -> Result<Vec<StudyRecord>, StoreError> {
        let connection = self.lock();
        let mut studies_query = connection
            .prepare("SELECT id, bundle_hash, spec FROM studies ORDER BY created_unix, rowid")?;
        let mut runs_query = connection.prepare(
            "SELECT run_id, config, seed_index FROM study_runs WHERE study_id = ?1
             ORDER BY config, seed_index",
        )?;
        let rows: Vec<(String, String, Vec<u8>)> = studies_query
            .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))?
            .collect::<Result<_, _>>()?;
        let mut studies = Vec::new();
        for (id, bundle_hash, spec) in rows {
            let runs = runs_query
                .query_map([&id], |r| {
                    Ok(Member {
                        run_id: r.get(0)?,
                        config: r.get(1)?,
                        seed_index: r.get(2)?,
                    })
                })?
                .collect::<Result<_, _>>()?;
            studies.push(StudyRecord {
                id,
                spec: proto::StudySpec::decode(spec.as_slice())?,
                bundle_hash,
                runs,
            });
        }
        Ok(studies)
    }

    pub fn set_state(&self, id: &str, state: RunState, error: &str) -> Result<(), StoreError> {
        self.lock().execute(
            "UPDATE runs SET state = ?2, error = ?3 WHERE id = ?1",
            params![id, state_on_disk(state), error],
        )?;
        Ok(())
    }

    /// Stores run `id`'s longer spec (an extension) with its total rounds, and the run
    /// queued again, so that a restart resumes it with its new budget.
    pub fn extend_run(
        &self,
        id: &str,
        spec: &proto::RunSpec,
        total_rounds: u32,
    ) -> Result<(), StoreError> {
        let changed = self.lock().execute(
            "UPDATE runs SET spec = ?2, evaluations = ?3, total_rounds = ?4, state = ?5,
             error = '' WHERE id = ?1",
            params![
                id,
                spec.encode_to_vec(),
                spec.evaluations as i64,
                total_rounds,
                state_on_disk(RunState::Queued),
            ],
        )?;
        if changed == 0 {
            return Err(StoreError::NoSuchRun(id.to_string()));
        }
        Ok(())
    }

    /// Commits one round and its evaluations, all or nothing.
    pub fn commit_round(
        &self,
        id: &str,
        record: &proto::RoundRecord,
        best: &Gait,
        evaluations: &[EvaluationRow<'_>],
    ) -> Result<(), StoreError> {
        let mut connection = self.lock();
        let tx = connection.transaction()?;
        let t = record.times.unwrap_or_default();
        tx.execute(
            "INSERT INTO rounds VALUES
             (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17)",
            params![
                id,
                record.round,
                record.best_fitness,
                record.round_best.is_finite().then_some(record.round_best),
                record.improved,
                serde_json::to_string(best)?,
                t.mutation,
                t.evaluation,
                t.selection,
                t.waiting,
                t.wall,
                t.slowest_candidate,
                t.episodes,
                record.strategy_state.as_ref().map(Message::encode_to_vec),
                record.candidates_clamped,
                (record.champion_evaluations > 0).then_some(record.champion_mean),
                record.champion_evaluations,
            ],
        )?;
        let mut insert = tx.prepare_cached(
            "INSERT INTO evaluations VALUES
             (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17)",
        )?;
        let mut gait = Vec::new();
        for e in evaluations {
            let (outcome, error) = match e.result {
                Ok(o) => (Some(o), None),
                Err(error) => (None, Some(error.as_str())),
            };
            gait_blob(e.gait, &mut gait);
            insert.execute(params![
                id,
                record.round,
                e.candidate,
                gait,
                outcome.map(|o| o.fitness),
                error,
                outcome.map(|o| o.lateral_drift),
                outcome.map(|o| o.final_height),
                outcome.map(|o| o.fell),
                outcome.map(|o| o.tracking_rms_deg),
                outcome.map(|o| o.tracking_max_deg),
                outcome.map(|o| o.steps as i64),
                outcome.map(|o| o.wall_time_s),
                e.worker,
                e.waited_s,
                e.attempts,
                (!e.confirmed_by.is_empty()).then(|| e.confirmed_by.join(",")),
            ])?;
        }
        drop(insert);
        tx.execute(
            "UPDATE runs SET state = ?2 WHERE id = ?1",
            params![id, state_on_disk(RunState::Running)],
        )?;
        tx.commit()?;
        Ok(())
    }

    /// Waits for a commit in progress, then folds the write-ahead log into the store file, so
    /// that a coordinator stopping leaves every committed round in `trot.sqlite` itself.
    pub fn checkpoint(&self) -> Result<(), StoreError> {
        self.lock()
            .query_row("PRAGMA wal_checkpoint(TRUNCATE)", [], |_| Ok(()))?;
        Ok(())
    }

    /// Every run, in creation order, as its status stands at its last committed round: an
    /// unfinished run with its rounds (it resumes, and watchers read them from memory), a
    /// finished one without them ([`Store::load_rounds`] reads them on demand).
    pub fn load_runs(&self) -> Result<Vec<proto::Run>, StoreError> {
        let connection = self.lock();
        let mut runs_query = connection.prepare(
            "SELECT id, bundle_hash, total_rounds, state, error, spec FROM runs
             ORDER BY created_unix, rowid",
        )?;
        let mut last_round_query = connection.prepare(&format!(
            "SELECT {ROUND_COLUMNS} FROM rounds WHERE run_id = ?1 ORDER BY round DESC LIMIT 1"
        ))?;
        let mut clamped_query = connection
            .prepare("SELECT COALESCE(SUM(candidates_clamped), 0) FROM rounds WHERE run_id = ?1")?;
        // Rows past a round's candidates (round 0 has one) are re-evaluations of its champion.
        let mut evaluated_query = connection.prepare(
            "SELECT COUNT(*), GROUP_CONCAT(DISTINCT worker), GROUP_CONCAT(DISTINCT confirmed_by),
                    COALESCE(SUM(round > 0 AND candidate >= ?2), 0)
             FROM evaluations WHERE run_id = ?1",
        )?;
        let rows: Vec<(String, String, u32, String, String, Vec<u8>)> = runs_query
            .query_map([], |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get(4)?,
                    r.get(5)?,
                ))
            })?
            .collect::<Result<_, _>>()?;
        let mut runs = Vec::new();
        for (id, bundle_hash, total_rounds, state, error, spec) in rows {
            let mut run = proto::Run {
                id: id.clone(),
                spec: Some(proto::RunSpec::decode(spec.as_slice())?),
                bundle_hash,
                total_rounds,
                error,
                best_fitness: f64::NEG_INFINITY,
                ..Default::default()
            };
            run.set_state(RunState::from_str_name(&state).unwrap_or(RunState::Unspecified));
            let rounds = if trot_proto::states::is_finished(&run) {
                read_rounds(&mut last_round_query, &id, None)?
            } else {
                read_rounds(&mut *rounds_query(&connection)?, &id, Some(0))?
            };
            if let Some((last, gait)) = rounds.last() {
                run.round = last.round;
                run.best_fitness = last.best_fitness;
                run.best_gait = Some(gait.clone().into());
            }
            if !trot_proto::states::is_finished(&run) {
                run.rounds = rounds.into_iter().map(|(record, _)| record).collect();
            }
            let candidates = run.spec.as_ref().map_or(0, |s| s.candidates);
            let (count, workers, confirmers, reevaluations): (
                i64,
                Option<String>,
                Option<String>,
                i64,
            ) = evaluated_query
                .query_row(params![id, candidates], |r| {
                    Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?))
                })
                .optional()?
                .unwrap_or((0, None, None, 0));
            run.evaluations_done = (count - reevaluations) as u64;
            run.champion_reevaluations_done = reevaluations as u64;
            let clamped: i64 = clamped_query.query_row([&id], |r| r.get(0))?;
            run.candidates_clamped = clamped as u64;
            let mut names = BTreeSet::new();
            for list in [workers, confirmers].into_iter().flatten() {
                names.extend(
                    list.split(',')
                        .filter(|w| !w.is_empty())
                        .map(str::to_string),
                );
            }
            run.workers = names.into_iter().collect();
            runs.push(run);
        }
        Ok(runs)
    }

    /// The committed rounds of run `id` from round `from` on, in order.
    pub fn load_rounds(&self, id: &str, from: u32) -> Result<Vec<proto::RoundRecord>, StoreError> {
        let connection = self.lock();
        let rounds = read_rounds(&mut *rounds_query(&connection)?, id, Some(from))?;
        Ok(rounds.into_iter().map(|(record, _)| record).collect())
    }
}

/// The query of a run's rounds from a round on.
fn rounds_query(connection: &Connection) -> rusqlite::Result<rusqlite::CachedStatement<'_>> {
    connection.prepare_cached(&format!(
        "SELECT {ROUND_COLUMNS} FROM rounds WHERE run_id = ?1 AND round >= ?2 ORDER BY round"
    ))
}

/// The columns of `rounds` that [`read_rounds`] reads, in its order.
const ROUND_COLUMNS: &str = "round, best_fitness, round_best, improved, best_gait, mutation_s, \
    evaluation_s, selection_s, waiting_s, wall_s, slowest_candidate_s, episodes_s, \
    strategy_state, candidates_clamped, champion_mean, champion_evaluations";

/// The rounds (each with the best gait after it) that `query` selects for run `id`, given
/// `from` as its second parameter if it takes one.
fn read_rounds(
    query: &mut rusqlite::Statement<'_>,
    id: &str,
    from: Option<u32>,
) -> Result<Vec<(proto::RoundRecord, Gait)>, StoreError> {
    let read = |r: &rusqlite::Row<'_>| {
        let times = proto::PhaseTimes {
            mutation: r.get(5)?,
            evaluation: r.get(6)?,
            selection: r.get(7)?,
            waiting: r.get(8)?,
            wall: r.get(9)?,
            slowest_candidate: r.get(10)?,
            episodes: r.get(11)?,
        };
        let record = proto::RoundRecord {
            round: r.get(0)?,
            best_fitness: r.get(1)?,
            round_best: r.get::<_, Option<f64>>(2)?.unwrap_or(f64::NEG_INFINITY),
            improved: r.get(3)?,
            times: Some(times),
            strategy_state: None,
            candidates_clamped: r.get(13)?,
            champion_mean: r.get::<_, Option<f64>>(14)?.unwrap_or_default(),
            champion_evaluations: r.get(15)?,
        };
        let state: Option<Vec<u8>> = r.get(12)?;
        Ok((record, r.get::<_, String>(4)?, state))
    };
    type Row = (proto::RoundRecord, String, Option<Vec<u8>>);
    let rows: rusqlite::Result<Vec<Row>> = match from {
        Some(from) => query.query_map(params![id, from], read)?.collect(),
        None => query.query_map([id], read)?.collect(),
    };
    rows?
        .into_iter()
        .map(|(mut record, gait, state)| {
            record.strategy_state = state
                .map(|bytes| proto::StrategyState::decode(bytes.as_slice()))
                .transpose()?;
            Ok((record, serde_json::from_str(&gait)?))
        })
        .collect()
}

/// An evaluation's gait as stored: `Gait::to_vector`'s order (omega, then every joint's
/// amplitude, phase, offset), each f64 little-endian, written into `out` (cleared first).
/// `Gait::from_vector` with the robot's joint count reads it back.
fn gait_blob(gait: &Gait, out: &mut Vec<u8>) {
    out.clear();
    let parts = [&gait.amplitude, &gait.phase, &gait.offset];
    for x in std::iter::once(&gait.omega).chain(parts.into_iter().flatten()) {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

/// For the store's tests: commits round `round` of run `id`, with `candidates` evaluations of
/// one gait.
#[cfg(test)]
pub(crate) fn commit_test_round(store: &Store, id: &str, round: u32, candidates: u32) {
    let gait = Gait {
        omega: 1.0,
        amplitude: vec![0.1],
        phase: vec![0.2],
        offset: vec![0.3],
    };
    let result = Ok(proto::Outcome::default());
    let evaluations: Vec<EvaluationRow> = (0..candidates)
        .map(|candidate| EvaluationRow {
            candidate,
            gait: &gait,
            result: &result,
            worker: "w",
            confirmed_by: &[],
            waited_s: 0.0,
            attempts: 1,
        })
        .collect();
    let record = proto::RoundRecord {
        round,
        times: Some(proto::PhaseTimes::default()),
        ..Default::default()
    };
    store
        .commit_round(id, &record, &gait, &evaluations)
        .unwrap();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A temporary folder, removed when dropped, and the path of a store in it.
    fn scratch() -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::Builder::new()
            .prefix("trot-store-")
            .tempdir()
            .unwrap();
        let path = dir.path().join("trot.sqlite");
        (dir, path)
    }

    /// Why `Store::open` refuses the file at `path`.
    fn refusal(path: &Path) -> String {
        Store::open(path).err().expect("a refusal").to_string()
    }

    /// Why `Store::open` refuses a file that `make` wrote with plain SQLite.
    fn refusal_of_sqlite_file(make: impl FnOnce(&Connection)) -> String {
        let (_dir, path) = scratch();
        make(&Connection::open(&path).unwrap());
        refusal(&path)
    }

    #[test]
    fn a_corrupt_or_foreign_file_is_refused_and_left_intact() {
        let (_dir, path) = scratch();
        let garbage = b"this is not a database, and it must survive being refused".repeat(100);
        std::fs::write(&path, &garbage).unwrap();
        let error = refusal(&path);
        assert!(error.contains("not a database"), "{error}");
        assert_eq!(std::fs::read(&path).unwrap(), garbage);

        let error = refusal_of_sqlite_file(|foreign| {
            foreign
                .execute_batch("CREATE TABLE runs (x INTEGER); PRAGMA user_version = 0;")
                .unwrap()
        });
        assert!(error.contains("already exists"), "{error}");
    }

    #[test]
    fn a_store_from_a_newer_trot_is_refused() {
        let error =
            refusal_of_sqlite_file(|newer| newer.pragma_update(None, "user_version", 99).unwrap());
        assert!(error.contains("schema version 99"), "{error}");
    }

    #[test]
    fn a_committed_round_reloads_exactly_and_reopening_keeps_it() {
        let (_dir, path) = scratch();
        let run = proto::Run {
            id: "r1".into(),
            spec: Some(proto::RunSpec {
                robot: "trotbot".into(),
                evaluations: 4,
                candidates: 2,
                seed: Some(3),
                mutation_scale: 0.1,
                ..Default::default()
            }),
            bundle_hash: "abc".into(),
            state: RunState::Queued as i32,
            total_rounds: 2,
            ..Default::default()
        };
        let gait = Gait {
            omega: 1.0 / 3.0,
            amplitude: vec![0.1 + 0.2],
            phase: vec![std::f64::consts::PI],
            offset: vec![-1e-300],
        };
        let record = proto::RoundRecord {
            round: 0,
            best_fitness: 0.123_456_789_012_345_67,
            round_best: 0.123_456_789_012_345_67,
            improved: true,
            times: Some(proto::PhaseTimes::default()),
            strategy_state: None,
            candidates_clamped: 1,
            champion_mean: 0.1 + 0.2,
            champion_evaluations: 3,
        };
        {
            let store = Store::open(&path).unwrap();
            store.insert_run(&run).unwrap();
            let result = Ok(proto::Outcome {
                fitness: record.best_fitness,
                ..Default::default()
            });
            let confirmed_by = ["v".to_string(), "u".to_string()];
            let row = EvaluationRow {
                candidate: 0,
                gait: &gait,
                result: &result,
                worker: "w",
                confirmed_by: &confirmed_by,
                waited_s: 0.0,
                attempts: 2,
            };
            store.commit_round("r1", &record, &gait, &[row]).unwrap();
        }
        let loaded = Store::open(&path).unwrap().load_runs().unwrap();
        assert_eq!(loaded.len(), 1);
        let run = &loaded[0];
        assert_eq!(run.state(), RunState::Running);
        assert_eq!(run.rounds, vec![record]);
        assert_eq!(run.best_gait, Some(gait.clone().into()));
        assert_eq!(run.evaluations_done, 1);
        assert_eq!(run.workers, ["u", "v", "w"]);
        let blob: Vec<u8> = Connection::open(&path)
            .unwrap()
            .query_row("SELECT gait FROM evaluations", [], |r| r.get(0))
            .unwrap();
        let vector: Vec<f64> = blob
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(Gait::from_vector(&vector, 1).unwrap(), gait);
    }

    #[test]
    fn a_round_s_strategy_state_reloads_exactly() {
        let (_dir, path) = scratch();
        let store = Store::open(&path).unwrap();
        let run = proto::Run {
            id: "r".into(),
            spec: Some(proto::RunSpec::default()),
            state: RunState::Queued as i32,
            ..Default::default()
        };
        store.insert_run(&run).unwrap();
        let gait = Gait {
            omega: 1.0 / 3.0,
            amplitude: vec![0.1 + 0.2],
            phase: vec![0.2],
            offset: vec![-1e-300],
        };
        let state = proto::StrategyState {
            state: Some(proto::strategy_state::State::Restarts(
                proto::RestartsState {
                    current: Some(gait.clone().into()),
                    current_fitness: f64::NEG_INFINITY,
                    flat_rounds: 3,
                    restarts: 2,
                },
            )),
        };
        let record = proto::RoundRecord {
            round: 0,
            times: Some(proto::PhaseTimes::default()),
            strategy_state: Some(state),
            ..Default::default()
        };
        store.commit_round("r", &record, &gait, &[]).unwrap();
        assert_eq!(
            store.load_rounds("r", 0).unwrap(),
            std::slice::from_ref(&record)
        );
        assert_eq!(store.load_runs().unwrap()[0].rounds, [record]);
    }

    #[test]
    fn a_finished_run_loads_without_its_rounds_which_load_on_demand() {
        let (_dir, path) = scratch();
        let store = Store::open(&path).unwrap();
        let run = proto::Run {
            id: "done".into(),
            spec: Some(proto::RunSpec::default()),
            state: RunState::Queued as i32,
            total_rounds: 2,
            ..Default::default()
        };
        store.insert_run(&run).unwrap();
        let gait = |omega| Gait {
            omega,
            amplitude: vec![0.1],
            phase: vec![0.2],
            offset: vec![0.3],
        };
        let records: Vec<proto::RoundRecord> = (0..3)
            .map(|round| proto::RoundRecord {
                round,
                best_fitness: f64::from(round) / 10.0,
                round_best: f64::from(round) / 10.0,
                improved: true,
                times: Some(proto::PhaseTimes::default()),
                strategy_state: None,
                candidates_clamped: round,
                champion_mean: 0.0,
                champion_evaluations: 0,
            })
            .collect();
        for record in &records {
            let best = gait(f64::from(record.round));
            store.commit_round("done", record, &best, &[]).unwrap();
        }
        store.set_state("done", RunState::Succeeded, "").unwrap();
        let loaded = &store.load_runs().unwrap()[0];
        assert!(loaded.rounds.is_empty(), "{:?}", loaded.rounds);
        assert_eq!((loaded.round, loaded.best_fitness), (2, 0.2));
        assert_eq!(loaded.best_gait, Some(gait(2.0).into()));
        assert_eq!(loaded.candidates_clamped, 3, "the rounds' clamps summed");
        assert_eq!(store.load_rounds("done", 0).unwrap(), records);
        assert_eq!(store.load_rounds("done", 1).unwrap(), records[1..]);
        assert!(store.load_rounds("done", 3).unwrap().is_empty());
    }
}

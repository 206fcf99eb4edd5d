//! A physical run's trials ([`crate::physical::trials`]), one row per attempt at a candidate, written the
//! moment a trial changes state (created, approved, performed, rejected, given a fitness), so
//! that a coordinator restarted at any moment knows which trials the robot already performed
//! and never performs them again. The gait is JSON (as a round's best gait), the evaluator's
//! outcome its protobuf bytes, the state its TrialState name.

use super::{Store, StoreError, now_unix};
use prost::Message;
use rusqlite::{Row, params};
use trot_proto::{self as proto, TrialState};
use trot_worker::Gait;

/// A trial's id: `RUN-ROUND-CANDIDATE-ATTEMPT` (run ids are hex digits, without dashes).
pub fn trial_id(run: &str, round: u32, candidate: u32, attempt: u32) -> String {
    format!("{run}-{round}-{candidate}-{attempt}")
}

const COLUMNS: &str = "run_id, round, candidate, attempt, state, gait, fitness, outcome, reason, \
                       worker, created_unix, updated_unix";

impl Store {
    /// Writes `trial` as it stands now (a new row, or its row replaced), its update time now.
    pub fn record_trial(&self, trial: &mut proto::Trial) -> Result<(), StoreError> {
        let now = now_unix();
        if trial.created_unix == 0.0 {
            trial.created_unix = now;
        }
        trial.updated_unix = now;
        let gait: Gait = trial.gait.clone().unwrap_or_default().into();
        let connection = self.lock();
        // A trial's change is durable before it is acted on, through a power cut too: its
        // commit syncs the log (FULL), where a round's commit survives a process crash only
        // (NORMAL, the store's setting; docs/store.md).
        connection.pragma_update(None, "synchronous", "FULL")?;
        let written = connection
            .prepare_cached(&format!(
                "INSERT OR REPLACE INTO trials ({COLUMNS})
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)"
            ))?
            .execute(params![
                trial.run_id,
                trial.round,
                trial.candidate,
                trial.attempt,
                trial.state().as_str_name(),
                serde_json::to_string(&gait)?,
                trial.fitness,
                trial.outcome.as_ref().map(Message::encode_to_vec),
                trial.reason,
                trial.worker,
                trial.created_unix,
                trial.updated_unix,
            ]);
        connection.pragma_update(None, "synchronous", "NORMAL")?;
        written?;
        Ok(())
    }

    /// The trials of run `id`, in order of round, candidate and attempt; of `round` alone if
    /// given.
    pub fn load_trials(
        &self,
        id: &str,
        round: Option<u32>,
    ) -> Result<Vec<proto::Trial>, StoreError> {
        let connection = self.lock();
        let mut query = connection.prepare_cached(&format!(
            "SELECT {COLUMNS} FROM trials WHERE run_id = ?1 AND (?2 IS NULL OR round = ?2)
             ORDER BY round, candidate, attempt"
        ))?;
        let rows = query.query_map(params![id, round], read_trial)?;
        let mut trials = Vec::new();
        for row in rows {
            let (mut trial, gait, outcome) = row?;
            let gait: Gait = serde_json::from_str(&gait)?;
            trial.gait = Some(gait.into());
            trial.outcome = outcome
                .map(|bytes| proto::Outcome::decode(bytes.as_slice()))
                .transpose()?;
            trials.push(trial);
        }
        Ok(trials)
    }
}

/// A row as a trial, with its gait's JSON and its outcome's bytes still to decode.
fn read_trial(row: &Row<'_>) -> rusqlite::Result<(proto::Trial, String, Option<Vec<u8>>)> {
    let state: String = row.get(4)?;
    let mut trial = proto::Trial {
        run_id: row.get(0)?,
        round: row.get(1)?,
        candidate: row.get(2)?,
        attempt: row.get(3)?,
        fitness: row.get(6)?,
        reason: row.get(8)?,
        worker: row.get(9)?,
        created_unix: row.get(10)?,
        updated_unix: row.get(11)?,
        ..Default::default()
    };
    trial.set_state(TrialState::from_str_name(&state).unwrap_or(TrialState::Unspecified));
    trial.id = trial_id(&trial.run_id, trial.round, trial.candidate, trial.attempt);
    Ok((trial, row.get(5)?, row.get(7)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trial_is_written_at_each_change_and_reads_back_exactly() {
        let folder = tempfile::tempdir().unwrap();
        let store = Store::open(&folder.path().join("trot.sqlite")).unwrap();
        let run = proto::Run {
            id: "0123456789ab".into(),
            spec: Some(proto::RunSpec::default()),
            ..Default::default()
        };
        store.insert_run(&run).unwrap();
        let gait = proto::Gait {
            omega: 0.1 + 0.2,
            amplitude: vec![1.0 / 3.0],
            phase: vec![-0.0],
            offset: vec![1e-300],
        };
        let mut trial = proto::Trial {
            id: trial_id(&run.id, 2, 1, 1),
            run_id: run.id.clone(),
            round: 2,
            candidate: 1,
            attempt: 1,
            state: TrialState::AwaitingApproval as i32,
            gait: Some(gait),
            ..Default::default()
        };
        store.record_trial(&mut trial).unwrap();
        trial.set_state(TrialState::Done);
        trial.fitness = Some(0.25);
        trial.outcome = Some(proto::Outcome {
            fitness: 0.5,
            steps: 7,
            ..Default::default()
        });
        trial.worker = "rig".into();
        store.record_trial(&mut trial).unwrap();
        assert_eq!(
            store.load_trials(&run.id, Some(2)).unwrap(),
            vec![trial.clone()]
        );
        assert_eq!(store.load_trials(&run.id, None).unwrap(), vec![trial]);
        assert!(store.load_trials(&run.id, Some(1)).unwrap().is_empty());
        assert!(store.delete_run(&run.id).unwrap());
        assert!(store.load_trials(&run.id, None).unwrap().is_empty());
    }
}

//! Runs and studies deleted from the store, and the bundles its runs still name: a deletion
//! takes a run's evaluations, rounds, trials and study membership with it in one transaction, so that
//! no copy or reader ever sees half a deleted run.

use super::{Store, StoreError};
use rusqlite::{Connection, Transaction, params};
use std::collections::BTreeSet;

/// Deletes run `id` and everything stored of it, within `tx`; false if no such run was stored.
fn delete_run(tx: &Transaction<'_>, id: &str) -> rusqlite::Result<bool> {
    for table in ["evaluations", "rounds", "trials", "study_runs"] {
        tx.prepare_cached(&format!("DELETE FROM {table} WHERE run_id = ?1"))?
            .execute([id])?;
    }
    Ok(tx.execute("DELETE FROM runs WHERE id = ?1", [id])? > 0)
}

/// Drops every run, study and upload that names bundle `hash` from the store `connection`
/// (a backup's copy, [`super::backup`]) in one transaction; returns the runs dropped.
pub(super) fn drop_users_of(connection: &Connection, hash: &str) -> rusqlite::Result<Vec<String>> {
    let tx = connection.unchecked_transaction()?;
    let runs: Vec<String> = tx
        .prepare("SELECT id FROM runs WHERE bundle_hash = ?1 ORDER BY id")?
        .query_map([hash], |r| r.get(0))?
        .collect::<Result<_, _>>()?;
    for run in &runs {
        delete_run(&tx, run)?;
    }
    tx.execute(
        "DELETE FROM study_runs WHERE study_id IN (SELECT id FROM studies WHERE bundle_hash = ?1)",
        [hash],
    )?;
    tx.execute("DELETE FROM studies WHERE bundle_hash = ?1", [hash])?;
    tx.execute("DELETE FROM uploaded_bundles WHERE hash = ?1", [hash])?;
    tx.commit()?;
    Ok(runs)
}

impl Store {
    /// Deletes run `id` with its rounds and evaluations, all or nothing; false if it was not
    /// stored.
    pub fn delete_run(&self, id: &str) -> Result<bool, StoreError> {
        let mut connection = self.lock();
        let tx = connection.transaction()?;
        let deleted = delete_run(&tx, id)?;
        tx.commit()?;
        Ok(deleted)
    }

    /// Deletes study `id` and every run of it (`runs`), with their rounds and evaluations,
    /// all or nothing.
    pub fn delete_study(&self, id: &str, runs: &[String]) -> Result<(), StoreError> {
        let mut connection = self.lock();
        let tx = connection.transaction()?;
        for run in runs {
            delete_run(&tx, run)?;
        }
        tx.execute("DELETE FROM study_runs WHERE study_id = ?1", [id])?;
        tx.execute("DELETE FROM studies WHERE id = ?1", [id])?;
        tx.commit()?;
        Ok(())
    }

    /// Whether some stored run or study still names the bundle `hash`, or it was uploaded
    /// (an uploaded bundle stays until the coordinator is told otherwise).
    pub fn bundle_in_use(&self, hash: &str) -> Result<bool, StoreError> {
        Ok(self.lock().query_row(
            "SELECT EXISTS (SELECT 1 FROM runs WHERE bundle_hash = ?1)
                 OR EXISTS (SELECT 1 FROM studies WHERE bundle_hash = ?1)
                 OR EXISTS (SELECT 1 FROM uploaded_bundles WHERE hash = ?1)",
            params![hash],
            |r| r.get(0),
        )?)
    }

    /// Every bundle hash a stored run or study names, and every uploaded one.
    pub fn bundles_in_use(&self) -> Result<BTreeSet<String>, StoreError> {
        let connection = self.lock();
        let mut query = connection.prepare(
            "SELECT bundle_hash FROM runs UNION SELECT bundle_hash FROM studies
             UNION SELECT hash FROM uploaded_bundles",
        )?;
        let hashes = query
            .query_map([], |r| r.get(0))?
            .collect::<Result<_, _>>()?;
        Ok(hashes)
    }
}

#[cfg(test)]
mod tests {
    use super::super::commit_test_round;
    use super::*;
    use crate::storage::store::{Member, StudyRecord};
    use trot_proto::{self as proto, RunState};

    fn run(id: &str, bundle: &str) -> proto::Run {
        proto::Run {
            id: id.into(),
            spec: Some(proto::RunSpec::default()),
            bundle_hash: bundle.into(),
            state: RunState::Queued as i32,
            total_rounds: 1,
            ..Default::default()
        }
    }

    fn commit_a_round(store: &Store, id: &str) {
        commit_test_round(store, id, 0, 1);
    }

    fn stored_ids(store: &Store) -> Vec<String> {
        store
            .load_runs()
            .unwrap()
            .into_iter()
            .map(|r| r.id)
            .collect()
    }

    fn count(store: &Store, query: &str) -> i64 {
        store.lock().query_row(query, [], |r| r.get(0)).unwrap()
    }

    #[test]
    fn a_deleted_run_leaves_nothing_behind_and_the_others_keep_theirs() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("trot.sqlite")).unwrap();
        store.insert_run(&run("a", "h1")).unwrap();
        store.insert_run(&run("b", "h1")).unwrap();
        store.insert_run(&run("c", "h2")).unwrap();
        assert_eq!(store.bundle_users("h1", 5).unwrap().runs, ["a", "b"]);
        assert_eq!(store.bundle_users("h1", 1).unwrap().runs, ["a"]);
        for id in ["a", "b", "c"] {
            commit_a_round(&store, id);
        }
        assert!(store.delete_run("c").unwrap());
        assert!(!store.delete_run("c").unwrap(), "deleted twice");
        assert_eq!(count(&store, "SELECT COUNT(*) FROM evaluations"), 2);
        assert_eq!(count(&store, "SELECT COUNT(*) FROM rounds"), 2);
        assert!(!store.bundle_in_use("h2").unwrap());
        assert!(store.delete_run("a").unwrap());
        assert!(store.bundle_in_use("h1").unwrap(), "b still uses it");
        assert_eq!(stored_ids(&store), ["b"]);
        assert_eq!(
            store.bundles_in_use().unwrap(),
            BTreeSet::from(["h1".into()])
        );
    }

    #[test]
    fn a_deleted_study_takes_its_runs_with_it() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(&dir.path().join("trot.sqlite")).unwrap();
        let study = StudyRecord {
            id: "s".into(),
            spec: proto::StudySpec::default(),
            bundle_hash: "h".into(),
            runs: ["x", "y"]
                .iter()
                .enumerate()
                .map(|(i, id)| Member {
                    run_id: id.to_string(),
                    config: i as u32,
                    seed_index: 0,
                })
                .collect(),
        };
        store
            .insert_study(&study, &[run("x", "h"), run("y", "h")])
            .unwrap();
        commit_a_round(&store, "x");
        store.insert_run(&run("alone", "h")).unwrap();
        let users = store.bundle_users("h", 5).unwrap();
        assert_eq!(users.studies, ["s"]);
        assert_eq!(users.runs.len(), 3, "{users:?}");
        store
            .delete_study("s", &["x".to_string(), "y".to_string()])
            .unwrap();
        assert!(store.load_studies().unwrap().is_empty());
        assert_eq!(stored_ids(&store), ["alone"]);
        assert_eq!(count(&store, "SELECT COUNT(*) FROM study_runs"), 0);
        assert_eq!(count(&store, "SELECT COUNT(*) FROM evaluations"), 0);
    }
}

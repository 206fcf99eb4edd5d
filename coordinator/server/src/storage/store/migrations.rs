//! The store's schema as ordered migrations. `PRAGMA user_version` counts the migrations a
//! store file has run; opening it runs the rest, each in its own transaction, and refuses a
//! file from a newer trot (a higher version than this one knows).
//!
//! Migrations are append-only: a released migration is never edited, removed or reordered,
//! since stores in the field have run it and will not run it again; a schema change is a new
//! migration at the end of [`MIGRATIONS`]. A test pins every released migration by position.

use super::StoreError;
use rusqlite::Connection;
use std::path::Path;

/// The schema, one migration per version: migration `i` takes a store from version `i` to
/// `i + 1`. Append only.
const MIGRATIONS: &[&str] = &[
    r#"
CREATE TABLE runs (
    id            TEXT PRIMARY KEY,
    created_unix  REAL NOT NULL,
    robot         TEXT NOT NULL,
    bundle_hash   TEXT NOT NULL,
    evaluations   INTEGER NOT NULL,
    candidates    INTEGER NOT NULL,
    seed          INTEGER NOT NULL,
    total_rounds  INTEGER NOT NULL,
    state         TEXT NOT NULL,
    error         TEXT NOT NULL DEFAULT '',
    spec          BLOB NOT NULL
);
CREATE TABLE rounds (
    run_id              TEXT NOT NULL REFERENCES runs(id),
    round               INTEGER NOT NULL,
    best_fitness        REAL NOT NULL,
    round_best          REAL,
    improved            INTEGER NOT NULL,
    best_gait           TEXT NOT NULL,
    mutation_s          REAL NOT NULL,
    evaluation_s        REAL NOT NULL,
    selection_s         REAL NOT NULL,
    waiting_s           REAL NOT NULL,
    wall_s              REAL NOT NULL,
    slowest_candidate_s REAL NOT NULL,
    PRIMARY KEY (run_id, round)
);
CREATE TABLE evaluations (
    run_id           TEXT NOT NULL REFERENCES runs(id),
    round            INTEGER NOT NULL,
    candidate        INTEGER NOT NULL,
    gait             TEXT NOT NULL,
    fitness          REAL,
    error            TEXT,
    lateral_drift    REAL,
    final_height     REAL,
    fell             INTEGER,
    tracking_rms_deg REAL,
    tracking_max_deg REAL,
    steps            INTEGER,
    episode_s        REAL,
    worker           TEXT NOT NULL,
    waited_s         REAL NOT NULL,
    PRIMARY KEY (run_id, round, candidate)
);
"#,
    r#"
ALTER TABLE evaluations ADD COLUMN attempts INTEGER NOT NULL DEFAULT 1;
"#,
    r#"
ALTER TABLE rounds ADD COLUMN episodes_s REAL NOT NULL DEFAULT 0;
CREATE TABLE studies (
    id            TEXT PRIMARY KEY,
    created_unix  REAL NOT NULL,
    name          TEXT NOT NULL,
    kind          TEXT NOT NULL,
    bundle_hash   TEXT NOT NULL,
    spec          BLOB NOT NULL
);
CREATE TABLE study_runs (
    study_id    TEXT NOT NULL REFERENCES studies(id),
    run_id      TEXT NOT NULL UNIQUE REFERENCES runs(id),
    config      INTEGER NOT NULL,
    seed_index  INTEGER NOT NULL,
    PRIMARY KEY (study_id, config, seed_index)
);
"#,
    r#"
ALTER TABLE evaluations ADD COLUMN confirmed_by TEXT;
"#,
    r#"
CREATE TABLE uploaded_bundles (
    hash          TEXT PRIMARY KEY,
    robot         TEXT NOT NULL,
    size          INTEGER NOT NULL,
    uploaded_unix REAL NOT NULL
);
"#,
    r#"
ALTER TABLE rounds ADD COLUMN strategy_state BLOB;
"#,
    r#"
CREATE TABLE trials (
    run_id        TEXT NOT NULL REFERENCES runs(id),
    round         INTEGER NOT NULL,
    candidate     INTEGER NOT NULL,
    attempt       INTEGER NOT NULL,
    state         TEXT NOT NULL,
    gait          TEXT NOT NULL,
    fitness       REAL,
    outcome       BLOB,
    reason        TEXT NOT NULL DEFAULT '',
    worker        TEXT NOT NULL DEFAULT '',
    created_unix  REAL NOT NULL,
    updated_unix  REAL NOT NULL,
    PRIMARY KEY (run_id, round, candidate, attempt)
);
"#,
    // Migration 8 (issue 14): each round's candidates clamped into the safety envelope, and
    // the champion re-evaluated for noisy fitness (its mean and evaluations after the round).
    r#"
ALTER TABLE rounds ADD COLUMN candidates_clamped INTEGER NOT NULL DEFAULT 0;
ALTER TABLE rounds ADD COLUMN champion_mean REAL;
ALTER TABLE rounds ADD COLUMN champion_evaluations INTEGER NOT NULL DEFAULT 0;
"#,
];

/// Brings the schema of `connection`, the store at `path`, up to the last migration.
pub(super) fn migrate(connection: &Connection, path: &Path) -> Result<(), StoreError> {
    let version: i64 = connection.pragma_query_value(None, "user_version", |r| r.get(0))?;
    let version = version.max(0) as usize;
    if version > MIGRATIONS.len() {
        return Err(StoreError::Newer {
            path: path.to_path_buf(),
            version,
            known: MIGRATIONS.len(),
        });
    }
    for (i, migration) in MIGRATIONS.iter().enumerate().skip(version) {
        let tx = connection.unchecked_transaction()?;
        tx.execute_batch(migration)?;
        tx.pragma_update(None, "user_version", (i + 1) as i64)?;
        tx.commit()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sha2::{Digest, Sha256};

    /// SHA-256 of every released migration's text, by position. When a migration is
    /// released, append its hash; never change one.
    const RELEASED: &[&str] = &[
        "65183d3c97c6027204e6772becd6ba6e757e56d4a4cf1841f4fa900a780584b4",
        "a8c38c8791d7da5954bc7aa7a8503480363081ba2c9a323661d6b4d5ad632d63",
        "00a6f5d4bcadb2897120fdd71009bbbe7cc787392ed6ca6e271950dd4abf5eb2",
        "55ee99a26699328ec6f539d3bbd6fc1a791b0e83de8c2ff58b83399c52064da6",
        "a508698131eb16d27fc5fdf64bb721a20382ad6da7ec471fee48d4871920013a",
        "44eea42d57ee50a9e1b494078df9444f03a5d754237ea1929fce8a6954f39490",
        "f1cf9748139741657b5164d6237042c4efec018b4d7e02d703d5439361070d15",
        "b7ad8503b7fb7af8a572694e2cf153f143f70c6b4f15f4d853d0531160a76131",
    ];

    #[test]
    fn released_migrations_are_unchanged_and_new_ones_only_appended() {
        assert!(
            MIGRATIONS.len() >= RELEASED.len(),
            "{} migrations, but {} were released: a released migration was removed",
            MIGRATIONS.len(),
            RELEASED.len()
        );
        for (i, (migration, released)) in MIGRATIONS.iter().zip(RELEASED).enumerate() {
            assert_eq!(
                hex::encode(Sha256::digest(migration)),
                *released,
                "migration {i} (to schema version {}) is not the released one: it was edited, \
                 or another was inserted before it. Migrations are append-only: add a new one \
                 at the end",
                i + 1
            );
        }
    }

    #[test]
    fn an_older_store_is_migrated_forward_to_the_last_version() {
        let connection = Connection::open_in_memory().unwrap();
        connection.execute_batch(MIGRATIONS[0]).unwrap();
        connection.pragma_update(None, "user_version", 1).unwrap();
        migrate(&connection, Path::new(":memory:")).unwrap();
        let version: i64 = connection
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .unwrap();
        assert_eq!(version, MIGRATIONS.len() as i64);
        let attempts: i64 = connection
            .query_row(
                "SELECT COUNT(*) FROM pragma_table_info('evaluations') WHERE name = 'attempts'",
                [],
                |r| r.get(0),
            )
            .unwrap();
        assert_eq!(attempts, 1, "migration 1 did not run");
    }
}

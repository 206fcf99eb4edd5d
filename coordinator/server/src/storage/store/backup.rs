//! Copies of a data folder (its store and robot bundles), taken while its coordinator runs, and
//! put back: how a batch job keeps its study on shared storage (deploy/slurm) while the live
//! store stays on a node's local disk, where SQLite's WAL works (WAL needs shared memory that
//! network file systems do not give).
//!
//! The store is copied with SQLite's online backup API: one consistent snapshot (the rounds
//! committed as of one moment, never half a round) beside a coordinator that keeps committing.
//! The snapshot is written beside its destination in rollback-journal mode (one self-contained
//! file, no `-wal` or `-shm`, fit for a network file system), checked, flushed to disk and
//! renamed into place whole: a copy interrupted at any moment leaves the previous one intact.
//! The store's snapshot comes first; then the bundles it names (its runs', studies' and uploads')
//! are copied, re-hashed and written whole by [`PackedBundle::unpack`], so that a copied store
//! never names a bundle the copy lacks. A run created after the snapshot is not in the copy. A
//! run the source deletes after the snapshot, its bundle pruned before the copy reaches it, is
//! dropped from the copy ([`Copied::dropped`]), as it is gone from the source: the copy is
//! checked against the source store, not against the coordinator's removal guard, which a copy
//! taken from another process (`trot store backup`) cannot hold. Only a bundle the source still
//! names but lacks, or holds damaged, is left out with its runs kept ([`Copied::damaged`]).
//!
//! A copy's folder is itself a data folder. Both directions claim (lock) the folder written
//! to, so that no coordinator uses it meanwhile and two copies never write it at once; the
//! folder read from is not claimed (its coordinator holds it). Restoring writes only into a
//! data folder that has no store yet: it never replaces rounds a coordinator committed there.
//! A restore also takes a store file alone, as `trot backup` fetches it from a coordinator.

use crate::storage::data_folder::{DataFolder, FolderError, bundles_in, store_in};
use rusqlite::backup::{Backup, StepResult};
use rusqlite::{Connection, OpenFlags};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use trot_worker::{BundleError, PackedBundle};

/// What a copy carried.
#[derive(Debug, Default, PartialEq)]
pub struct Copied {
    /// Runs in the copied store.
    pub runs: u64,
    /// Bundles copied or found already there, intact.
    pub bundles: usize,
    /// Bundles the copied store names that are missing from the source or do not hash as
    /// their name says, left out: their runs fail when a coordinator reopens them, here as there.
    pub damaged: Vec<String>,
    /// Runs in the store's snapshot that the source deleted (and whose bundle it pruned) before
    /// their bundle was copied: dropped from the copy, as they are gone from the source.
    pub dropped: Vec<String>,
}

/// Why a copy was refused or failed. Nothing in the destination was replaced.
#[derive(Debug, thiserror::Error)]
pub enum BackupError {
    #[error("{} holds no store (trot.sqlite): nothing to copy", folder.display())]
    NoStore { folder: PathBuf },
    #[error(
        "{} already holds a store: a restore writes only into a data folder without one \
         (choose another data folder, or remove that one's trot.sqlite)",
        folder.display()
    )]
    HasStore { folder: PathBuf },
    #[error("{} is not a trot store: {problem}", path.display())]
    NotAStore { path: PathBuf, problem: String },
    /// The folder written to cannot be claimed (another coordinator or copy holds it).
    #[error(transparent)]
    Folder(#[from] FolderError),
    #[error(
        "{} stayed locked for {} s: its coordinator was busy recovering it; try again",
        path.display(),
        BUSY_PATIENCE.as_secs()
    )]
    Busy { path: PathBuf },
    #[error("copying {} to {}: {source}", from.display(), to.display())]
    Sqlite {
        from: PathBuf,
        to: PathBuf,
        source: rusqlite::Error,
    },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A bundle that could not be written into the destination.
    #[error(transparent)]
    Bundle(#[from] BundleError),
}

/// Copies the data folder `data` (its coordinator may be running) into the folder `to`, made
/// if missing; a store already there is replaced whole by the new copy.
pub fn back_up(data: &Path, to: &Path) -> Result<Copied, BackupError> {
    let target = DataFolder::claim(to)?;
    copy(data, &target)
}

/// Copies the folder `from` (a copy [`back_up`] made, or any data folder no coordinator runs
/// on), or the store file `from` that `trot backup` wrote, into the data folder `data`, made
/// if missing; refused if `data` holds a store. A store file brings no bundles: those of its
/// unfinished runs must be in `data`'s bundles folder already for them to resume.
pub fn restore(from: &Path, data: &Path) -> Result<Copied, BackupError> {
    let target = DataFolder::claim(data)?;
    if target.store().exists() {
        return Err(BackupError::HasStore {
            folder: data.to_path_buf(),
        });
    }
    copy(from, &target)
}

/// Copies `from`, a data folder or a store file alone (as `trot backup` writes it), into `to`.
fn copy(from: &Path, to: &DataFolder) -> Result<Copied, BackupError> {
    copy_around(from, to, || {})
}

/// [`copy`], calling `between` after the store's snapshot and before its bundles are copied:
/// where a create or a deletion in the source falls relative to the copy (the tests put them
/// there).
fn copy_around(
    from: &Path,
    to: &DataFolder,
    between: impl FnOnce(),
) -> Result<Copied, BackupError> {
    if from.is_file() {
        let runs = copy_store(from, &to.store())?;
        return Ok(Copied {
            runs,
            ..Copied::default()
        });
    }
    let store = store_in(from);
    if !store.is_file() {
        return Err(BackupError::NoStore {
            folder: from.to_path_buf(),
        });
    }
    let staged = Staged::snapshot(&store, &to.store())?;
    between();
    let mut copied = Copied::default();
    let (source, target) = (bundles_in(from), to.bundles());
    std::fs::create_dir_all(&target).map_err(io(&target))?;
    for hash in staged.named_bundles()? {
        if !source.join(&hash).exists() && !staged.source_names(&hash)? {
            // Deleted in the source since the snapshot, and its bundle pruned: gone from the
            // copy too, as it is from the source.
            copied.dropped.extend(staged.drop_users_of(&hash)?);
            continue;
        }
        match PackedBundle::read_unpacked(&source, &hash) {
            Ok(packed) => {
                packed.unpack(&target)?;
                copied.bundles += 1;
            }
            Err(error) => {
                tracing::warn!("left out of the copy: {error}");
                copied.damaged.push(hash);
            }
        }
    }
    copied.runs = staged.finish()?;
    Ok(copied)
}

/// How long a copy waits for a store its coordinator holds locked (only while SQLite recovers
/// it: under WAL, readers wait for no writer).
const BUSY_PATIENCE: Duration = Duration::from_secs(10);
const BUSY_PAUSE: Duration = Duration::from_millis(20);

/// Copies the store `from` (its coordinator may be running) to `to` with the online backup
/// API, through a checked file beside `to` renamed into place; returns the copy's count of
/// runs. `trot backup` sends such a copy ([`crate::storage::snapshot`]).
pub fn copy_store(from: &Path, to: &Path) -> Result<u64, BackupError> {
    Staged::snapshot(from, to)?.finish()
}

/// A snapshot of a store, written and checked beside its destination but not yet in place:
/// the bundles it names are copied, and what the source deleted since is dropped from it, before
/// [`Staged::finish`] puts it there.
struct Staged {
    source: Connection,
    copy: Connection,
    staging: PathBuf,
    from: PathBuf,
    to: PathBuf,
}

impl Staged {
    fn snapshot(from: &Path, to: &Path) -> Result<Staged, BackupError> {
        let sqlite = sqlite(from, to);
        let staging = to.with_file_name("trot.sqlite.partial");
        remove_if_present(&staging)?;
        remove_sidecars(&staging)?;
        // Opened for writing, never created: a missing file is an error, not an empty store.
        let source = Connection::open_with_flags(
            from,
            OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(sqlite)?;
        source.busy_timeout(BUSY_PATIENCE).map_err(sqlite)?;
        let copy = write_checked(&source, &staging, from, to);
        if copy.is_err() {
            remove_if_present(&staging).ok();
        }
        Ok(Staged {
            source,
            copy: copy?,
            staging,
            from: from.to_path_buf(),
            to: to.to_path_buf(),
        })
    }

    /// Every bundle the copy's runs, studies and uploads name, in order.
    fn named_bundles(&self) -> Result<Vec<String>, BackupError> {
        let mut query = self
            .copy
            .prepare(NAMED_BUNDLES)
            .map_err(sqlite(&self.from, &self.to))?;
        let hashes = query
            .query_map([], |r| r.get(0))
            .and_then(|rows| rows.collect::<Result<Vec<String>, _>>())
            .map_err(sqlite(&self.from, &self.to))?;
        Ok(hashes.into_iter().filter(|h| !h.is_empty()).collect())
    }

    /// Whether the source store names bundle `hash` now.
    fn source_names(&self, hash: &str) -> Result<bool, BackupError> {
        let query = format!("SELECT EXISTS ({NAMED_BUNDLES_WHERE})");
        self.source
            .query_row(&query, [hash], |r| r.get(0))
            .map_err(sqlite(&self.from, &self.to))
    }

    /// Drops from the copy every run, study and upload that names bundle `hash`; returns the
    /// runs dropped.
    fn drop_users_of(&self, hash: &str) -> Result<Vec<String>, BackupError> {
        super::removal::drop_users_of(&self.copy, hash).map_err(sqlite(&self.from, &self.to))
    }

    /// Counts the copy's runs, closes it, flushes it to disk and renames it into place.
    fn finish(self) -> Result<u64, BackupError> {
        let sqlite = sqlite(&self.from, &self.to);
        let runs = self
            .copy
            .query_row("SELECT COUNT(*) FROM runs", [], |r| r.get::<_, i64>(0))
            .map_err(sqlite)? as u64;
        self.copy.close().map_err(|(_, e)| sqlite(e))?;
        std::fs::File::open(&self.staging)
            .and_then(|file| file.sync_all())
            .map_err(io(&self.staging))?;
        // A journal or log left beside the file replaced would be applied to the new one.
        remove_sidecars(&self.to)?;
        std::fs::rename(&self.staging, &self.to).map_err(io(&self.to))?;
        Ok(runs)
    }
}

/// The bundles a store names: its runs', its studies' and the uploaded ones.
const NAMED_BUNDLES: &str = "SELECT bundle_hash FROM runs UNION SELECT bundle_hash FROM studies
     UNION SELECT hash FROM uploaded_bundles ORDER BY 1";
/// Whether a store names bundle `?1`.
const NAMED_BUNDLES_WHERE: &str = "SELECT 1 FROM runs WHERE bundle_hash = ?1
     UNION ALL SELECT 1 FROM studies WHERE bundle_hash = ?1
     UNION ALL SELECT 1 FROM uploaded_bundles WHERE hash = ?1";

/// Writes the snapshot of `source` (the store `from`) into the new file `staging` and checks
/// it; returns the open copy.
fn write_checked(
    source: &Connection,
    staging: &Path,
    from: &Path,
    to: &Path,
) -> Result<Connection, BackupError> {
    let sqlite = sqlite(from, to);
    let mut copy = Connection::open(staging).map_err(sqlite)?;
    snapshot(source, &mut copy, from).map_err(|e| match e {
        Snapshot::Busy => BackupError::Busy {
            path: from.to_path_buf(),
        },
        Snapshot::Sqlite(e) => sqlite(e),
    })?;
    check(&copy).map_err(|e| match e {
        Checked::Refused(problem) => BackupError::NotAStore {
            path: from.to_path_buf(),
            problem,
        },
        Checked::Sqlite(e) => sqlite(e),
    })?;
    Ok(copy)
}

enum Snapshot {
    Busy,
    Sqlite(rusqlite::Error),
}

/// Copies every page of `source` into `copy` in one step (one read transaction: one moment's
/// committed state), retrying while the source is locked, for up to [`BUSY_PATIENCE`].
fn snapshot(source: &Connection, copy: &mut Connection, path: &Path) -> Result<(), Snapshot> {
    let backup = Backup::new(source, copy).map_err(Snapshot::Sqlite)?;
    let started = Instant::now();
    loop {
        match backup.step(-1).map_err(Snapshot::Sqlite)? {
            StepResult::Done => return Ok(()),
            StepResult::More => {}
            StepResult::Busy | StepResult::Locked if started.elapsed() < BUSY_PATIENCE => {
                tracing::debug!("{} is locked; copying it again", path.display());
                std::thread::sleep(BUSY_PAUSE);
            }
            // Still locked, or a result a later rusqlite added: the copy did not finish.
            _ => return Err(Snapshot::Busy),
        }
    }
}

enum Checked {
    Refused(String),
    Sqlite(rusqlite::Error),
}

impl From<rusqlite::Error> for Checked {
    fn from(e: rusqlite::Error) -> Checked {
        Checked::Sqlite(e)
    }
}

/// Puts the fresh copy in rollback-journal mode and checks that it is an intact trot store.
fn check(copy: &Connection) -> Result<(), Checked> {
    let mode: String = copy.query_row("PRAGMA journal_mode = DELETE", [], |r| r.get(0))?;
    if !mode.eq_ignore_ascii_case("delete") {
        return Err(Checked::Refused(format!(
            "its copy stays in journal mode {mode}"
        )));
    }
    let integrity: String = copy.query_row("PRAGMA quick_check", [], |r| r.get(0))?;
    if integrity != "ok" {
        return Err(Checked::Refused(format!(
            "its integrity check says {integrity}"
        )));
    }
    let version: i64 = copy.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    let has_runs: bool = copy.query_row(
        "SELECT EXISTS (SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'runs')",
        [],
        |r| r.get(0),
    )?;
    if version == 0 || !has_runs {
        return Err(Checked::Refused(format!(
            "no runs table at schema version {version}: not written by a trot coordinator"
        )));
    }
    Ok(())
}

/// Removes the files SQLite keeps beside the database `path` (its rollback journal, its
/// write-ahead log and that log's index), where present.
fn remove_sidecars(path: &Path) -> Result<(), BackupError> {
    for suffix in ["-journal", "-wal", "-shm"] {
        let mut name = path.as_os_str().to_owned();
        name.push(suffix);
        remove_if_present(Path::new(&name))?;
    }
    Ok(())
}

fn remove_if_present(file: &Path) -> Result<(), BackupError> {
    match std::fs::remove_file(file) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        removed => removed.map_err(io(file)),
    }
}

fn sqlite<'a>(from: &'a Path, to: &'a Path) -> impl Fn(rusqlite::Error) -> BackupError + Copy + 'a {
    move |source| BackupError::Sqlite {
        from: from.to_path_buf(),
        to: to.to_path_buf(),
        source,
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BackupError + '_ {
    move |source| BackupError::Io {
        path: path.to_path_buf(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::storage::store::{Store, commit_test_round};
    use std::sync::atomic::{AtomicBool, Ordering};
    use trot_proto::{self as proto, RunState};
    use trot_worker::RobotBundle;

    const CANDIDATES: u32 = 4;

    fn folder() -> tempfile::TempDir {
        tempfile::Builder::new()
            .prefix("trot-backup-")
            .tempdir()
            .unwrap()
    }

    /// A store in the data folder `data` holding one run of [`CANDIDATES`] per round.
    fn store_with_a_run(data: &Path) -> Store {
        let store = Store::open(&store_in(data)).unwrap();
        store
            .insert_run(&proto::Run {
                id: "r1".into(),
                spec: Some(proto::RunSpec {
                    candidates: CANDIDATES,
                    ..Default::default()
                }),
                state: RunState::Queued as i32,
                total_rounds: 1_000_000,
                ..Default::default()
            })
            .unwrap();
        store
    }

    /// Commits round `round` of run r1, all [`CANDIDATES`] evaluations with it.
    fn commit(store: &Store, round: u32) {
        commit_test_round(store, "r1", round, CANDIDATES);
    }

    fn count(connection: &Connection, table: &str) -> u64 {
        connection
            .query_row(&format!("SELECT COUNT(*) FROM {table}"), [], |r| {
                r.get::<_, i64>(0)
            })
            .unwrap() as u64
    }

    #[test]
    fn copies_taken_while_rounds_are_committed_hold_whole_rounds_and_open_as_stores() {
        let (data, copies) = (folder(), folder());
        let store = store_with_a_run(data.path());
        let stop = AtomicBool::new(false);
        let seen = std::thread::scope(|scope| {
            scope.spawn(|| {
                let mut round = 0;
                while !stop.load(Ordering::Relaxed) {
                    commit(&store, round);
                    round += 1;
                }
            });
            let mut seen = std::collections::BTreeSet::new();
            let started = Instant::now();
            while seen.len() < 5 && started.elapsed() < Duration::from_secs(60) {
                let to = copies.path().join(seen.len().to_string());
                assert_eq!(back_up(data.path(), &to).unwrap().runs, 1);
                let copy = Connection::open(store_in(&to)).unwrap();
                let mode: String = copy
                    .query_row("PRAGMA journal_mode", [], |r| r.get(0))
                    .unwrap();
                assert_eq!(mode, "delete");
                let rounds = count(&copy, "rounds");
                assert_eq!(
                    count(&copy, "evaluations"),
                    rounds * u64::from(CANDIDATES),
                    "a copy holds part of a round"
                );
                seen.insert(rounds);
            }
            stop.store(true, Ordering::Relaxed);
            seen
        });
        assert!(
            seen.len() >= 5,
            "copies did not see the rounds move: {seen:?}"
        );
        let copy = copies.path().join("4");
        assert!(!copy.join("trot.sqlite-wal").exists());
        let restored = data.path().join("restored");
        restore(&copy, &restored).unwrap();
        let runs = Store::open(&store_in(&restored))
            .unwrap()
            .load_runs()
            .unwrap();
        assert_eq!(runs.len(), 1);
        assert_eq!(runs[0].rounds.len() as u64, *seen.last().unwrap());
    }

    #[test]
    fn a_new_copy_replaces_the_last_one_whole_and_a_refused_one_leaves_it() {
        let (data, to) = (folder(), folder());
        let store = store_with_a_run(data.path());
        commit(&store, 0);
        back_up(data.path(), to.path()).unwrap();
        commit(&store, 1);
        back_up(data.path(), to.path()).unwrap();
        let copy = || Connection::open(store_in(to.path())).unwrap();
        assert_eq!(count(&copy(), "rounds"), 2);

        let foreign = folder();
        Connection::open(store_in(foreign.path()))
            .unwrap()
            .execute_batch("CREATE TABLE other (x INTEGER)")
            .unwrap();
        let refusal = back_up(foreign.path(), to.path()).unwrap_err();
        assert!(
            matches!(refusal, BackupError::NotAStore { .. }),
            "{refusal}"
        );
        assert!(
            refusal
                .to_string()
                .contains("not written by a trot coordinator")
        );
        assert_eq!(count(&copy(), "rounds"), 2, "the last copy was replaced");
        assert!(!to.path().join("trot.sqlite.partial").exists());

        let empty = folder();
        let refusal = back_up(empty.path(), to.path()).unwrap_err();
        assert!(matches!(refusal, BackupError::NoStore { .. }), "{refusal}");
        assert!(refusal.to_string().contains("holds no store"), "{refusal}");
    }

    #[test]
    fn a_restore_writes_only_into_a_data_folder_without_a_store_nobody_holds() {
        let (data, backup, target) = (folder(), folder(), folder());
        let store = store_with_a_run(data.path());
        commit(&store, 0);
        back_up(data.path(), backup.path()).unwrap();

        let held = DataFolder::claim(target.path()).unwrap();
        let refusal = restore(backup.path(), target.path()).unwrap_err();
        assert!(
            matches!(refusal, BackupError::Folder(FolderError::Busy { .. })),
            "{refusal}"
        );
        drop(held);
        restore(backup.path(), target.path()).unwrap();

        let refusal = restore(backup.path(), target.path()).unwrap_err();
        assert!(matches!(refusal, BackupError::HasStore { .. }), "{refusal}");
        assert!(refusal.to_string().contains("already holds a store"));
        // A copy into a folder a coordinator holds is refused the same way.
        let held = DataFolder::claim(backup.path()).unwrap();
        let refusal = back_up(data.path(), backup.path()).unwrap_err();
        assert!(matches!(refusal, BackupError::Folder(_)), "{refusal}");
        drop(held);
    }

    /// The built-in robot's bundle, made distinct by `tag` (an extra file), unpacked into the
    /// data folder `data`.
    fn bundle_in(data: &Path, tag: &str) -> PackedBundle {
        let mut packed = PackedBundle::pack(&RobotBundle::builtin().unwrap()).unwrap();
        packed
            .files
            .push((format!("{tag}.txt"), tag.as_bytes().to_vec()));
        packed.files.sort();
        std::fs::create_dir_all(bundles_in(data)).unwrap();
        packed.unpack(&bundles_in(data)).unwrap();
        packed
    }

    /// Records a finished run `id` of the bundle `hash` in `store`.
    fn finished_run(store: &Store, id: &str, hash: &str) {
        store
            .insert_run(&proto::Run {
                id: id.into(),
                bundle_hash: hash.into(),
                state: RunState::Succeeded as i32,
                total_rounds: 1,
                ..Default::default()
            })
            .unwrap();
    }

    /// The runs of the store in the data folder `data`, and whether each one's bundle is there.
    fn runs_with_bundles(data: &Path) -> Vec<(String, bool)> {
        let connection = Connection::open(store_in(data)).unwrap();
        let mut query = connection
            .prepare("SELECT id, bundle_hash FROM runs ORDER BY id")
            .unwrap();
        query
            .query_map([], |r| Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?)))
            .unwrap()
            .map(|row| {
                let (id, hash) = row.unwrap();
                let present = !hash.is_empty() && bundles_in(data).join(&hash).is_dir();
                (id, present)
            })
            .collect()
    }

    #[test]
    fn the_bundles_the_store_names_are_copied_as_they_were_and_damaged_ones_left_out() {
        let (data, to) = (folder(), folder());
        let store = store_with_a_run(data.path());
        commit(&store, 0);
        let packed = bundle_in(data.path(), "intact");
        finished_run(&store, "r2", &packed.hash());
        let damaged = "0".repeat(64);
        let damaged_folder = bundles_in(data.path()).join(&damaged);
        std::fs::create_dir(&damaged_folder).unwrap();
        std::fs::write(damaged_folder.join("robot.toml"), "not this bundle").unwrap();
        finished_run(&store, "r3", &damaged);
        let unnamed = bundle_in(data.path(), "unnamed");

        let copied = back_up(data.path(), to.path()).unwrap();
        assert_eq!(
            copied,
            Copied {
                runs: 3,
                bundles: 1,
                damaged: vec![damaged.clone()],
                dropped: Vec::new(),
            }
        );
        let hash = packed.hash();
        let read = PackedBundle::read_unpacked(&bundles_in(to.path()), &hash).unwrap();
        assert_eq!(read.hash(), hash);
        assert!(!bundles_in(to.path()).join(&damaged).exists());
        assert!(
            !bundles_in(to.path()).join(unnamed.hash()).exists(),
            "a bundle no run names is not copied"
        );
    }

    #[test]
    fn a_run_created_while_a_copy_is_taken_is_in_it_with_its_bundle_or_not_at_all() {
        let (data, to) = (folder(), folder());
        let store = store_with_a_run(data.path());
        let first = bundle_in(data.path(), "first");
        finished_run(&store, "r2", &first.hash());
        let target = DataFolder::claim(to.path()).unwrap();
        let copied = copy_around(data.path(), &target, || {
            let second = bundle_in(data.path(), "second");
            finished_run(&store, "r3", &second.hash());
        })
        .unwrap();
        assert_eq!(copied.runs, 2, "the snapshot came first: {copied:?}");
        let runs = runs_with_bundles(to.path());
        assert_eq!(runs, [("r1".into(), false), ("r2".into(), true)]);
    }

    #[test]
    fn a_run_deleted_and_its_bundle_pruned_while_a_copy_is_taken_is_dropped_from_it() {
        let (data, to) = (folder(), folder());
        let store = store_with_a_run(data.path());
        let kept = bundle_in(data.path(), "kept");
        let pruned = bundle_in(data.path(), "pruned");
        finished_run(&store, "r2", &kept.hash());
        finished_run(&store, "r3", &pruned.hash());
        let target = DataFolder::claim(to.path()).unwrap();
        let copied = copy_around(data.path(), &target, || {
            assert!(store.delete_run("r3").unwrap());
            std::fs::remove_dir_all(bundles_in(data.path()).join(pruned.hash())).unwrap();
        })
        .unwrap();
        assert_eq!(copied.dropped, ["r3"]);
        assert_eq!(copied.runs, 2);
        assert_eq!(copied.bundles, 1);
        let runs = runs_with_bundles(to.path());
        assert_eq!(runs, [("r1".into(), false), ("r2".into(), true)]);
    }
}

//! The output folder, written whole or not at all: everything goes into a temporary sibling
//! folder (so the final rename stays on one file system), which replaces the target only once
//! complete. An existing target is refused unless forced; a failure midway leaves it untouched
//! and the temporary folder is removed when dropped.

use super::error::{ReportError, io};
use std::path::{Path, PathBuf};
use tempfile::TempDir;

pub struct Staging {
    dir: TempDir,
    out: PathBuf,
}

impl Staging {
    /// Refuses an existing `out` unless `force`, then makes the temporary folder beside it
    /// (and `out`'s parent folders if missing).
    pub fn new(out: &Path, force: bool) -> Result<Staging, ReportError> {
        if out.symlink_metadata().is_ok() && !force {
            return Err(ReportError::Exists(out.to_path_buf()));
        }
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(io(&parent))?;
        let name = out.file_name().unwrap_or_default().to_string_lossy();
        let dir = tempfile::Builder::new()
            .prefix(&format!(".{name}.partial-"))
            .tempdir_in(&parent)
            .map_err(io(&parent))?;
        Ok(Staging {
            dir,
            out: out.to_path_buf(),
        })
    }

    /// Where to write the files.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Moves the finished folder into place, replacing whatever `out` held (only reachable
    /// with force), and returns `out`.
    pub fn finish(self) -> Result<PathBuf, ReportError> {
        let out = self.out;
        if out.symlink_metadata().is_ok() {
            // Set the old one aside first so that `out` is never missing its files for long
            // and never half old, half new.
            let parent = self.dir.path().parent().expect("a temp dir has a parent");
            let old = tempfile::Builder::new()
                .prefix(".replaced-")
                .tempdir_in(parent)
                .map_err(io(parent))?;
            let aside = old.path().join("old");
            std::fs::rename(&out, &aside).map_err(io(&out))?;
            std::fs::rename(self.dir.keep(), &out).map_err(io(&out))?;
            // Dropping `old` deletes what was replaced.
            return Ok(out);
        }
        std::fs::rename(self.dir.keep(), &out).map_err(io(&out))?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_existing_folder_is_refused_without_force_and_replaced_with_it() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("out");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("old.txt"), "old").unwrap();
        assert!(matches!(
            Staging::new(&out, false),
            Err(ReportError::Exists(_))
        ));
        assert!(out.join("old.txt").exists());

        let staging = Staging::new(&out, true).unwrap();
        std::fs::write(staging.path().join("new.txt"), "new").unwrap();
        assert_eq!(staging.finish().unwrap(), out);
        assert!(out.join("new.txt").exists() && !out.join("old.txt").exists());
        let left: Vec<_> = std::fs::read_dir(root.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "temporary folders left behind: {left:?}");
    }

    #[test]
    fn an_abandoned_staging_leaves_nothing() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("nested/out");
        let staging = Staging::new(&out, false).unwrap();
        std::fs::write(staging.path().join("half.txt"), "half").unwrap();
        drop(staging);
        assert!(!out.exists());
        assert_eq!(
            std::fs::read_dir(root.path().join("nested"))
                .unwrap()
                .count(),
            0
        );
    }
}

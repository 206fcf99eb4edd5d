//! The bundles clients uploaded (UploadBundle), recorded in the store so that they outlive
//! restarts: the sweep on opening and the pruning after a deletion keep every bundle listed
//! here ([`Store::bundles_in_use`]), and ListBundles pages through them in upload order, until
//! DeleteBundle takes one off the list ([`Store::delete_upload`]) once no run or study names
//! it ([`Store::bundle_users`]).

use super::{Store, StoreError, now_unix};
use rusqlite::{OptionalExtension, params};
use trot_proto as proto;

/// One page of uploaded bundles: those after the token, and the token of the next page.
pub struct UploadPage {
    pub bundles: Vec<proto::UploadBundleResponse>,
    /// The hash of the page's last bundle, if more follow it.
    pub more_after: Option<String>,
}

/// The stored runs and studies that name a bundle (the first so many of each).
#[derive(Debug, Default, PartialEq)]
pub struct BundleUsers {
    pub runs: Vec<String>,
    pub studies: Vec<String>,
}

impl BundleUsers {
    pub fn is_empty(&self) -> bool {
        self.runs.is_empty() && self.studies.is_empty()
    }
}

impl Store {
    /// Records an uploaded bundle; one uploaded again keeps its place in the order.
    pub fn record_upload(&self, upload: &proto::UploadBundleResponse) -> Result<(), StoreError> {
        self.lock().execute(
            "INSERT OR IGNORE INTO uploaded_bundles (hash, robot, size, uploaded_unix)
             VALUES (?1, ?2, ?3, ?4)",
            params![upload.hash, upload.robot, upload.size as i64, now_unix()],
        )?;
        Ok(())
    }

    /// Takes the bundle `hash` off the uploaded list; false if it was not on it.
    pub fn delete_upload(&self, hash: &str) -> Result<bool, StoreError> {
        let deleted = self
            .lock()
            .execute("DELETE FROM uploaded_bundles WHERE hash = ?1", [hash])?;
        Ok(deleted > 0)
    }

    /// The ids of the stored runs and studies that name the bundle `hash`, at most `limit` of
    /// each, in creation order.
    pub fn bundle_users(&self, hash: &str, limit: usize) -> Result<BundleUsers, StoreError> {
        let connection = self.lock();
        let ids = |table: &str| -> Result<Vec<String>, StoreError> {
            let mut query = connection.prepare_cached(&format!(
                "SELECT id FROM {table} WHERE bundle_hash = ?1 ORDER BY created_unix, rowid LIMIT ?2"
            ))?;
            let ids = query
                .query_map(params![hash, limit as i64], |r| r.get(0))?
                .collect::<Result<_, _>>()?;
            Ok(ids)
        };
        Ok(BundleUsers {
            runs: ids("runs")?,
            studies: ids("studies")?,
        })
    }

    /// At most `size` uploaded bundles after the one of hash `after` (from the first without
    /// it), in upload order; `None` if `after` names no uploaded bundle.
    pub fn uploads_page(
        &self,
        after: Option<&str>,
        size: usize,
    ) -> Result<Option<UploadPage>, StoreError> {
        let connection = self.lock();
        let start: i64 = match after {
            None => 0,
            Some(hash) => match connection
                .query_row(
                    "SELECT rowid FROM uploaded_bundles WHERE hash = ?1",
                    [hash],
                    |r| r.get(0),
                )
                .optional()?
            {
                Some(rowid) => rowid,
                None => return Ok(None),
            },
        };
        let mut query = connection.prepare_cached(
            "SELECT hash, robot, size FROM uploaded_bundles WHERE rowid > ?1
             ORDER BY rowid LIMIT ?2",
        )?;
        let mut bundles = query
            .query_map(params![start, size as i64 + 1], |r| {
                Ok(proto::UploadBundleResponse {
                    hash: r.get(0)?,
                    robot: r.get(1)?,
                    size: r.get::<_, i64>(2)? as u64,
                })
            })?
            .collect::<Result<Vec<_>, _>>()?;
        let more = bundles.len() > size;
        bundles.truncate(size);
        let more_after = more
            .then(|| bundles.last().map(|b| b.hash.clone()))
            .flatten();
        Ok(Some(UploadPage {
            bundles,
            more_after,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn upload(hash: &str) -> proto::UploadBundleResponse {
        proto::UploadBundleResponse {
            hash: hash.into(),
            robot: "trotbot".into(),
            size: 7,
        }
    }

    #[test]
    fn uploads_page_in_order_are_kept_from_the_sweep_and_survive_reopening() {
        let folder = tempfile::tempdir().unwrap();
        let path = folder.path().join("trot.sqlite");
        {
            let store = Store::open(&path).unwrap();
            for hash in ["c", "a", "b", "a"] {
                store.record_upload(&upload(hash)).unwrap();
            }
        }
        let store = Store::open(&path).unwrap();
        let first = store.uploads_page(None, 2).unwrap().unwrap();
        let hashes: Vec<_> = first.bundles.iter().map(|b| b.hash.as_str()).collect();
        assert_eq!(hashes, ["c", "a"]);
        assert_eq!(first.more_after.as_deref(), Some("a"));
        let last = store.uploads_page(Some("a"), 2).unwrap().unwrap();
        assert_eq!(last.bundles, [upload("b")]);
        assert_eq!(last.more_after, None);
        assert!(store.uploads_page(Some("zzz"), 2).unwrap().is_none());
        assert!(store.bundle_in_use("b").unwrap());
        assert_eq!(store.bundles_in_use().unwrap().len(), 3);
    }

    #[test]
    fn a_deleted_upload_is_off_the_list_and_no_longer_in_use() {
        let folder = tempfile::tempdir().unwrap();
        let store = Store::open(&folder.path().join("trot.sqlite")).unwrap();
        store.record_upload(&upload("a")).unwrap();
        store.record_upload(&upload("b")).unwrap();
        assert_eq!(store.bundle_users("a", 5).unwrap(), BundleUsers::default());
        assert!(store.delete_upload("a").unwrap());
        assert!(!store.delete_upload("a").unwrap(), "deleted twice");
        assert!(!store.bundle_in_use("a").unwrap());
        let listed = store.uploads_page(None, 10).unwrap().unwrap();
        assert_eq!(listed.bundles, [upload("b")]);
    }
}

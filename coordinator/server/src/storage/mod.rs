//! Storage: what outlives the process. The SQLite store of runs, rounds, evaluations and trials;
//! copies of it (snapshots, backups); the data folder that holds it, checked and locked; robot
//! bundles by content hash and their cache in memory.
//!
//! - [`store`]: the SQLite file that keeps runs, rounds and evaluations across restarts, its
//!   append-only schema migrations, deletions and copies (online backups).
//! - [`snapshot`]: a copy of the running store for `trot backup`, staged in the data folder.
//! - [`data_folder`]: the data folder, checked writable and locked: one coordinator each.
//! - [`bundles`]: robot bundles by content hash, for workers to fetch, held in memory up to a
//!   cap of bytes ([`byte_lru`]) and read back from the data folder past it; those no run uses
//!   removed.

pub mod bundles;
pub mod byte_lru;
pub mod data_folder;
pub mod snapshot;
pub mod store;

//! A coordinator's store copied: `trot store backup|restore`, on its data folder, and `trot
//! backup`, over gRPC from a running coordinator.

use super::connection::CoordinatorUrl;
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum StoreCommand {
    /// Copy a data folder, its coordinator running or not, into a folder that then holds the
    /// store in rollback-journal mode (fit for a network file system) and the bundles; a copy
    /// already there is replaced whole, once the new one is complete.
    Backup {
        /// The coordinator's data folder.
        #[arg(long)]
        data: PathBuf,
        /// The folder to copy into (made if missing).
        #[arg(long)]
        to: PathBuf,
    },
    /// Copy a backup into a data folder that has no store yet, for a coordinator to start on:
    /// a folder `trot store backup` wrote (store and bundles), or a store file alone as `trot
    /// backup` writes it (no bundles).
    Restore {
        /// The backup: the folder `trot store backup` wrote to, or the file `trot backup` wrote.
        #[arg(long, value_name = "DIR|FILE")]
        from: PathBuf,
        /// The data folder to restore into (made if missing; refused if it holds a store).
        #[arg(long)]
        data: PathBuf,
    },
}

#[derive(Debug, Args)]
pub struct BackupArgs {
    #[command(flatten)]
    pub coordinator: CoordinatorUrl,
    /// The file to write (written beside it, then renamed into place once complete and
    /// checked); refused if it exists, unless --force.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace --out if it exists.
    #[arg(long)]
    pub force: bool,
}

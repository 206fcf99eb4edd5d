//! `trot robot`: a bundle shown as it was loaded, and the bundles a coordinator keeps for runs
//! to name by hash.

use super::connection::CoordinatorUrl;
use clap::Subcommand;
use std::path::PathBuf;
use trot_worker::bundle::BUILTIN_NAME;

#[derive(Debug, Subcommand)]
pub enum RobotCommand {
    /// Print what was loaded: links, masses, joints, driven joints and their bounds.
    Show {
        /// A robot bundle folder (robot.toml, a URDF, its meshes), its robot.toml, a bare URDF, or
        /// builtin:trotbot, the project's robot compiled into the binary (docs/robots.md).
        #[arg(default_value = BUILTIN_NAME)]
        robot: PathBuf,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Keep a robot bundle on the coordinator, for runs and studies to name by its hash; prints
    /// the hash (uploading it again is no error and prints the same).
    Upload {
        /// A robot bundle folder (robot.toml, a URDF, its meshes), its robot.toml, a bare URDF, or
        /// builtin:trotbot, the project's robot compiled into the binary (docs/robots.md).
        #[arg(default_value = BUILTIN_NAME)]
        robot: PathBuf,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
    /// List the bundles uploaded to the coordinator, the oldest first.
    List {
        #[command(flatten)]
        coordinator: CoordinatorUrl,
        /// Print as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Delete an uploaded bundle from the coordinator (refused while a stored run or study
    /// uses it, naming them: delete those first).
    Delete {
        /// The bundle's hash, as `trot robot upload` printed it.
        hash: String,
        #[command(flatten)]
        coordinator: CoordinatorUrl,
    },
}

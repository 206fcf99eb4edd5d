//! `trot backup --out FILE`: a running coordinator's store, copied by its online backup and
//! streamed in chunks (the Backup call), written to a file beside FILE, checked against the
//! size and SHA-256 the coordinator sends last, flushed to disk and only then renamed to
//! FILE: an interrupted backup leaves no FILE, or the one that was there. An existing FILE is
//! refused unless --force (checked before anything is fetched, and again at the rename).

use super::client::connect;
use crate::cli::BackupArgs;
use crate::exit::InvalidInput;
use crate::views::data::backed_up;
use anyhow::{Context, anyhow, bail};
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::Path;
use std::time::Instant;
use trot_proto::{BackupRequest, BackupSummary, backup_chunk::Part};

pub async fn run(args: &BackupArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let out = &args.out;
    if !args.force && out.symlink_metadata().is_ok() {
        return Err(exists(out).into());
    }
    let folder = match out.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    if !folder.is_dir() {
        return Err(InvalidInput(format!(
            "--out {}: the folder {} does not exist",
            out.display(),
            folder.display()
        ))
        .into());
    }
    let mut staging = tempfile::Builder::new()
        .prefix(".trot-backup-")
        .tempfile_in(folder)
        .with_context(|| format!("creating a file in {}", folder.display()))?;
    let mut stream = connect(&args.coordinator)
        .await?
        .backup(BackupRequest {})
        .await?
        .into_inner();
    let (mut digest, mut size, mut summary) = (Sha256::new(), 0u64, None::<BackupSummary>);
    while let Some(chunk) = stream.message().await? {
        match chunk.part {
            Some(Part::Data(data)) if summary.is_none() => {
                staging
                    .write_all(&data)
                    .with_context(|| format!("writing {}", staging.path().display()))?;
                digest.update(&data);
                size += data.len() as u64;
            }
            Some(Part::Data(_)) => bail!("the coordinator sent data after the backup's summary"),
            Some(Part::Summary(sent)) => summary = Some(sent),
            None => bail!("the coordinator sent a backup message with neither data nor summary"),
        }
    }
    let summary = summary.ok_or_else(|| {
        anyhow!("the backup ended before its summary ({size} bytes received): it was cut short")
    })?;
    let sha256 = hex::encode(digest.finalize());
    if (size, sha256.as_str()) != (summary.size, summary.sha256.as_str()) {
        bail!(
            "the backup received ({size} bytes, sha256 {sha256}) is not what the coordinator \
             sent ({} bytes, sha256 {})",
            summary.size,
            summary.sha256
        );
    }
    staging
        .as_file()
        .sync_all()
        .with_context(|| format!("flushing {}", staging.path().display()))?;
    let placed = if args.force {
        staging.persist(out)
    } else {
        staging.persist_noclobber(out)
    };
    placed.map_err(|e| match e.error.kind() {
        std::io::ErrorKind::AlreadyExists => anyhow::Error::from(exists(out)),
        _ => anyhow::Error::from(e.error)
            .context(format!("renaming the backup to {}", out.display())),
    })?;
    std::fs::File::open(folder)
        .and_then(|f| f.sync_all())
        .with_context(|| format!("flushing the folder {}", folder.display()))?;
    super::print(&backed_up(&summary, out, started.elapsed().as_secs_f64()))
}

fn exists(out: &Path) -> InvalidInput {
    InvalidInput(format!(
        "--out {} exists: choose another file, or pass --force to replace it",
        out.display()
    ))
}

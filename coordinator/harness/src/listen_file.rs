//! The listen file: where `trot coordinator --listen-file PATH` writes the address it bound
//! (one `IP:PORT` line) once its store is open and its runs resumed, so that a program that
//! started it on port 0 learns the port without reading its log. Both sides are here: the
//! coordinator writes with [`write`], the harness reads with [`read`].
//!
//! The file appears whole or not at all: it is written beside its final name and renamed.

use std::io::Write;
use std::net::SocketAddr;
use std::path::Path;

/// Writes `address` to `path`, atomically.
pub fn write(path: &Path, address: SocketAddr) -> std::io::Result<()> {
    let folder = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    let mut file = tempfile::NamedTempFile::new_in(folder)?;
    writeln!(file, "{address}")?;
    file.as_file().sync_all()?;
    file.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// The address in the listen file at `path`, or `None` while there is no such file yet.
pub fn read(path: &Path) -> Result<Option<SocketAddr>, ListenFileError> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(ListenFileError::Unreadable(e)),
    };
    text.trim()
        .parse()
        .map(Some)
        .map_err(|_| ListenFileError::NotAnAddress(text))
}

#[derive(Debug, thiserror::Error)]
pub enum ListenFileError {
    #[error("{0}")]
    Unreadable(#[source] std::io::Error),
    #[error("not an IP:PORT address: {0:?}")]
    NotAnAddress(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_address_written_is_read_back_and_a_missing_file_is_none() {
        let folder = tempfile::tempdir().unwrap();
        let path = folder.path().join("address");
        assert!(read(&path).unwrap().is_none());
        let address: SocketAddr = "127.0.0.1:50123".parse().unwrap();
        write(&path, address).unwrap();
        assert_eq!(read(&path).unwrap(), Some(address));
        // Only the file itself is left: no temporary sibling.
        assert_eq!(std::fs::read_dir(folder.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_file_that_is_not_an_address_is_refused_saying_what_it_holds() {
        let folder = tempfile::tempdir().unwrap();
        let path = folder.path().join("address");
        std::fs::write(&path, "listening on 127.0.0.1:1\n").unwrap();
        let error = read(&path).unwrap_err().to_string();
        assert!(error.contains("listening on"), "{error}");
    }
}

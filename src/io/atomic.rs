//! Atomic file writes: the bytes go to a temporary file beside the target,
//! which is flushed and then renamed over it, so a failed run never leaves a
//! half-written file where a good one was.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use thiserror::Error;

/// A file could not be written.
#[derive(Debug, Error)]
#[error("{path}: cannot write: {source}")]
pub struct WriteError {
    /// The file that was being written.
    pub path: PathBuf,
    /// What the OS said.
    pub source: std::io::Error,
}

/// Writes `bytes` to `path` atomically (temp file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let err = |source| WriteError {
        path: path.to_path_buf(),
        source,
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut file = File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
}

/// A file written bit by bit (rows streamed as they are made) that appears
/// at its path only when [`AtomicWriter::commit`] is called; dropped
/// uncommitted, it leaves whatever was there before.
pub struct AtomicWriter {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<BufWriter<File>>,
}

impl AtomicWriter {
    /// Starts writing `path` (into a temporary file beside it).
    pub fn create(path: &Path) -> Result<Self, WriteError> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let tmp = path.with_file_name(format!(".{name}.{}.part", std::process::id()));
        let file = File::create(&tmp).map_err(|source| WriteError {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            file: Some(BufWriter::new(file)),
        })
    }

    /// Appends `text`.
    pub fn write(&mut self, text: &str) -> Result<(), WriteError> {
        let file = self
            .file
            .as_mut()
            .expect("an uncommitted writer has its file");
        file.write_all(text.as_bytes())
            .map_err(|source| WriteError {
                path: self.path.clone(),
                source,
            })
    }

    /// Flushes the file and renames it into place.
    pub fn commit(mut self) -> Result<(), WriteError> {
        let file = self
            .file
            .take()
            .expect("an uncommitted writer has its file");
        let result = file
            .into_inner()
            .map_err(|e| e.into_error())
            .and_then(|f| f.sync_all())
            .and_then(|()| std::fs::rename(&self.tmp, &self.path));
        result.map_err(|source| WriteError {
            path: self.path.clone(),
            source,
        })
    }
}

impl Drop for AtomicWriter {
    fn drop(&mut self) {
        // Committed or not, the temporary file never stays behind.
        let _ = std::fs::remove_file(&self.tmp);
    }
}

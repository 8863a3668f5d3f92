//! The files servocell writes: [`OutputFile`], a file every output goes through, and
//! [`write_atomically`], for the files that must be whole or absent (`summary.json`,
//! a sweep's `trials.csv` and aggregates): written to a temporary file next to the
//! target, flushed to the disk, then renamed over it.
//!
//! Test hook: with `SERVOCELL_TEST_DISK_BYTES=N` in the environment every
//! [`OutputFile`] of the process shares a budget of `N` bytes, past which writes fail
//! as on a full disk (`StorageFull`) — a tiny filesystem without root.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

/// The environment variable of the test hook.
pub const DISK_BYTES_VAR: &str = "SERVOCELL_TEST_DISK_BYTES";

/// The bytes left of the test hook's budget (`None`: no budget).
fn budget() -> Option<&'static AtomicU64> {
    static BUDGET: OnceLock<Option<AtomicU64>> = OnceLock::new();
    BUDGET
        .get_or_init(|| {
            std::env::var(DISK_BYTES_VAR)
                .ok()
                .and_then(|v| v.trim().parse::<u64>().ok())
                .map(AtomicU64::new)
        })
        .as_ref()
}

/// Take up to `wanted` bytes of the budget; how many were granted.
fn grant(wanted: usize) -> usize {
    let Some(left) = budget() else {
        return wanted;
    };
    let mut granted = 0;
    let _ = left.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |l| {
        granted = (wanted as u64).min(l) as usize;
        Some(l - granted as u64)
    });
    granted
}

fn disk_full() -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::StorageFull,
        format!("No space left on device ({DISK_BYTES_VAR})"),
    )
}

/// A file being written.
#[derive(Debug)]
pub struct OutputFile {
    file: File,
}

impl OutputFile {
    /// Create (or truncate) `path`.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(Self {
            file: File::create(path)?,
        })
    }

    /// Open `path` to append to it (created when absent).
    pub fn append(path: &Path) -> std::io::Result<Self> {
        Ok(Self {
            file: std::fs::OpenOptions::new()
                .append(true)
                .create(true)
                .open(path)?,
        })
    }

    /// Ask the OS to put what was written on the disk (`fsync` of the data).
    pub fn sync(&self) -> std::io::Result<()> {
        self.file.sync_data()
    }

    /// A second handle on the same open file (to [`Self::sync`] it while a writer
    /// owns the first).
    pub fn try_clone(&self) -> std::io::Result<Self> {
        Ok(Self {
            file: self.file.try_clone()?,
        })
    }
}

impl std::io::Seek for OutputFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if buf.is_empty() {
            return Ok(0);
        }
        let n = grant(buf.len());
        if n == 0 {
            return Err(disk_full());
        }
        let written = self.file.write(&buf[..n])?;
        if let (Some(left), true) = (budget(), written < n) {
            left.fetch_add((n - written) as u64, Ordering::SeqCst);
        }
        Ok(written)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

/// The temporary file [`write_atomically`] writes before renaming it to `path`: in the
/// same folder (a rename does not cross filesystems), hidden, named for the process.
pub fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Write `path` whole or not at all: `write` fills a temporary file next to it, which
/// is flushed to the disk and renamed to `path`; on any error the temporary file is
/// removed and `path` is left as it was (absent, or its previous content).
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let temporary = temporary_path(path);
    let result = (|| {
        let file = OutputFile::create(&temporary)?;
        let mut w = std::io::BufWriter::with_capacity(1 << 16, file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync()?;
        std::fs::rename(&temporary, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_atomic_write_leaves_the_previous_file_and_no_temporary() {
        let dir = std::env::temp_dir().join(format!("servocell-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.json");
        write_atomically(&path, |w| w.write_all(b"first\n")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"first\n");
        let e = write_atomically(&path, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("the disk is gone"))
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "the disk is gone");
        assert_eq!(std::fs::read(&path).unwrap(), b"first\n");
        assert!(!temporary_path(&path).exists());
        // A path whose parent is a file: the error, and nothing written.
        let under_a_file = path.join("x.json");
        assert!(write_atomically(&under_a_file, |w| w.write_all(b"x")).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}

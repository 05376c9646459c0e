//! One writer per output: an exclusive advisory lock on `<out>.lock`, held for the whole
//! `run` (or `merge`), so that a second process on the same output (a resubmitted Slurm task
//! that is still alive, a second `--resume` or `--force`) is refused instead of replacing the
//! first one's partial file under it.
//!
//! The lock is `flock(2)` through [`std::fs::File::try_lock`]; the kernel drops it when the
//! process ends in any way (also `kill -9`), so a stale lock file never blocks a later run.
//! The file holds the holder's PID and host name, for the message of the refused process.
//! It is removed while still locked at the end; a process that locked a file which has been
//! removed or replaced since it opened it (checked by device and inode) locks again. What
//! the lock guarantees on shared file systems is in `docs/cluster.md`.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use crate::error::OutputError;

/// Why the lock cannot be taken.
#[derive(Debug)]
pub(crate) enum LockError {
    /// Another process holds it; `holder` is what it wrote into the lock file.
    Held { path: PathBuf, holder: String },
    /// The lock file cannot be created.
    Io(OutputError),
}

/// A held lock on an output (or none, where the file system does not support locks).
#[derive(Debug)]
pub(crate) struct OutputLock {
    path: PathBuf,
    file: Option<File>,
}

/// `<out>.lock`.
pub(crate) fn lock_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".lock");
    PathBuf::from(s)
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown host".into())
}

#[cfg(unix)]
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::Metadata, _: &std::fs::Metadata) -> bool {
    true
}

/// Whether an error of `try_lock` means "this file system has no locks" (rather than a
/// real failure): ENOLCK, ENOSYS, EOPNOTSUPP, or the standard library's `Unsupported`.
fn unsupported(e: &std::io::Error) -> bool {
    e.kind() == std::io::ErrorKind::Unsupported || matches!(e.raw_os_error(), Some(37 | 38 | 95))
}

impl OutputLock {
    /// Takes the lock of `out` (creating its folder), or says who holds it. On a file system
    /// without locks it warns on stderr and goes on unlocked; the row check before the final
    /// rename still catches a second writer.
    pub(crate) fn acquire(out: &Path) -> Result<Self, LockError> {
        let path = lock_path(out);
        let io = |source| {
            LockError::Io(OutputError::Io {
                path: path.clone(),
                source,
            })
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| {
                LockError::Io(OutputError::Io {
                    path: dir.to_path_buf(),
                    source,
                })
            })?;
        }
        for _ in 0..8 {
            let mut options = OpenOptions::new();
            options.read(true).write(true).create(true).truncate(false);
            #[cfg(unix)]
            std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, crate::io::O_NOFOLLOW);
            let mut file = options.open(&path).map_err(io)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut holder = String::new();
                    let _ = file.read_to_string(&mut holder);
                    let holder = holder.trim().to_string();
                    return Err(LockError::Held {
                        path,
                        holder: if holder.is_empty() {
                            "a process that has not written its PID yet".into()
                        } else {
                            holder
                        },
                    });
                }
                Err(std::fs::TryLockError::Error(e)) if unsupported(&e) => {
                    crate::note!(
                        "warning: {}: this file system does not support file locks ({e}); a second process on this output is not refused, only caught by the row check at the end",
                        path.display()
                    );
                    return Ok(Self { path, file: None });
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
            }
            // The file may have been removed (by a holder finishing) between our open and our
            // lock: then we hold a lock nobody else sees. Lock the file at the path instead.
            let mine = file.metadata().map_err(io)?;
            match std::fs::metadata(&path) {
                Ok(there) if same_file(&mine, &there) => {}
                _ => continue,
            }
            file.set_len(0).map_err(io)?;
            file.rewind().map_err(io)?;
            writeln!(file, "PID {} on {}", std::process::id(), host()).map_err(io)?;
            file.flush().map_err(io)?;
            return Ok(Self {
                path,
                file: Some(file),
            });
        }
        Err(io(std::io::Error::other(
            "the lock file keeps being replaced by other processes",
        )))
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Removed while still locked: a process waiting on the old file notices (inode check).
        if self.file.is_some() {
            let _ = std::fs::remove_file(&self.path);
        }
        self.file = None;
    }
}

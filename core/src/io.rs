//! File helpers shared by every writer: nothing half-written is ever left under the final name.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::error::OutputError;

/// Writes `path` through `write` into `path.tmp`, syncs it to the disk, renames it into place
/// and syncs the folder (so that after a crash of the machine the name holds either the old
/// file or the complete new one); on error the temporary file is removed.
pub fn write_atomically<F>(path: &Path, write: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<(), OutputError>,
{
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    let tmp = tmp_name(path);
    let file = create_no_follow(&tmp).map_err(io(&tmp))?;
    let mut w = BufWriter::new(file);
    let res = write(&mut w)
        .and_then(|()| {
            use std::io::Write;
            w.flush().map_err(io(&tmp))
        })
        .and_then(|()| w.get_ref().sync_all().map_err(io(&tmp)));
    drop(w);
    let res = res.and_then(|()| std::fs::rename(&tmp, path).map_err(io(path)));
    match res {
        Ok(()) => {
            sync_dir(path);
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Syncs the folder holding `path`, so that a rename or removal in it survives a crash of
/// the machine. Best effort: some file systems cannot sync a folder, and the data itself is
/// synced already.
pub fn sync_dir(path: &Path) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Writes a text file atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), OutputError> {
    write_atomically(path, |w| {
        use std::io::Write;
        w.write_all(text.as_bytes())
            .map_err(|source| OutputError::Io {
                path: path.to_path_buf(),
                source,
            })
    })
}

fn io(p: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: p.to_path_buf(),
        source,
    }
}

/// Creates (or truncates) `path` for writing without following a symbolic link there (on
/// Unix `O_NOFOLLOW`: a link fails to open instead of having its target overwritten).
pub fn create_no_follow(path: &Path) -> std::io::Result<File> {
    let mut o = std::fs::OpenOptions::new();
    o.write(true).create(true).truncate(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(O_NOFOLLOW);
    }
    o.open(path)
}

/// `O_NOFOLLOW` of Linux and the BSDs (the standard library does not name it).
#[cfg(all(unix, any(target_os = "linux", target_os = "android")))]
pub const O_NOFOLLOW: i32 = 0o400000;
#[cfg(all(unix, not(any(target_os = "linux", target_os = "android"))))]
pub const O_NOFOLLOW: i32 = 0x0100;

fn tmp_name(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

/// `eprintln!` that cannot panic: with stderr closed (`2>&1 | head -1`, `2>&-`) the message
/// is lost, never the command's result or its exit code.
#[macro_export]
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

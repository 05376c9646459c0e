//! The invocation beside a results file: `<file>.provenance.json`, written after the file is
//! complete. The results file records what determines its bytes (the sweep, the seed, the
//! build, the command without execution-only flags: `docs/schema.md`) and so is the same
//! whatever the thread count, the date or the machine; what differs between two invocations
//! that wrote the same bytes (every flag as typed, the thread count, when, where) goes into
//! this file instead, so that neither rule gives way to the other.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use serde::Serialize;

use crate::build_info;
use crate::error::OutputError;

/// What `<file>.provenance.json` holds.
#[derive(Debug, Serialize)]
pub(crate) struct Provenance {
    /// The results file.
    pub file: String,
    /// The whole command line as typed, every flag included, each word as a POSIX shell word.
    pub command: String,
    /// The working folder it ran in.
    pub cwd: String,
    /// UTC start and end, RFC 3339 (`2026-12-24T02:50:00Z`).
    pub started: String,
    pub finished: String,
    pub seconds: f64,
    /// Worker threads (`run`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// Rows written (`run`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<usize>,
    /// `version commit[-dirty]`, the dirty flag and the compiler, as in the file's metadata.
    pub build: String,
    pub dirty: String,
    pub rustc: String,
    /// The machine's name (`/etc/hostname` or `$HOSTNAME`), empty when unknown.
    pub host: String,
}

/// The sidecar's path: `<file>.provenance.json`.
pub fn path_of(file: &Path) -> PathBuf {
    let mut p = file.as_os_str().to_owned();
    p.push(".provenance.json");
    PathBuf::from(p)
}

/// `t` as RFC 3339 UTC to the second (the civil date from days since 1970, Howard Hinnant's
/// algorithm).
pub fn rfc3339(t: SystemTime) -> String {
    let secs = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + (m <= 2) as i64;
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

fn host() -> String {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_default()
}

/// Writes `<file>.provenance.json` (atomically) for an invocation that started at `started`
/// and has just completed `file`.
pub fn write(
    file: &Path,
    started: SystemTime,
    threads: Option<usize>,
    rows: Option<usize>,
) -> Result<(), OutputError> {
    let finished = SystemTime::now();
    let b = build_info::get();
    let p = Provenance {
        file: file.display().to_string(),
        command: std::env::args_os()
            .map(|a| super::engine::shell_word(&a.to_string_lossy()))
            .collect::<Vec<_>>()
            .join(" "),
        cwd: std::env::current_dir()
            .map(|d| d.display().to_string())
            .unwrap_or_default(),
        started: rfc3339(started),
        finished: rfc3339(finished),
        seconds: finished
            .duration_since(started)
            .map_or(0.0, |d| d.as_secs_f64()),
        threads,
        rows,
        build: b.describe(),
        dirty: b.dirty_text().to_string(),
        rustc: b.rustc.clone(),
        host: host(),
    };
    let text = serde_json::to_string_pretty(&p).expect("plain data serializes") + "\n";
    crate::io::write_text(&path_of(file), &text)
}

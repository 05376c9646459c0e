//! The build's identity: the crate's version, the git commit the binary was built from,
//! whether its work tree had uncommitted changes, and the compiler. Only the binary knows the
//! commit at build time (`cli/build.rs`); it hands the identity to the library at start
//! ([`set`], from [`crate::cli::main`]), and the library reads it at run time ([`get`]) to
//! write it into every results file. The library itself bakes in nothing that changes with a
//! commit, so a commit that changes no source file recompiles only the few lines of the
//! binary (ripgrep's pattern).

use std::sync::OnceLock;

/// The identity of a build.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Build {
    /// The `consensus-mc` library's version.
    pub version: &'static str,
    /// The git commit (`git rev-parse HEAD`), or `unknown` outside a git checkout.
    pub commit: String,
    /// Whether the work tree had uncommitted changes to tracked files; `None` when unknown.
    pub dirty: Option<bool>,
    /// The compiler (`rustc --version`), or `unknown`.
    pub rustc: String,
}

impl Build {
    /// The identity of a program that is not the `consensus-mc` binary and gave none (a test
    /// or a library user calling the library directly): commit and compiler unknown.
    pub fn unknown() -> Self {
        Self {
            version: env!("CARGO_PKG_VERSION"),
            commit: "unknown".into(),
            dirty: None,
            rustc: "unknown".into(),
        }
    }

    /// `version commit`, the commit followed by `-dirty` when the tree was dirty: what
    /// `--version` prints and what a resumed partial file is compared with.
    pub fn describe(&self) -> String {
        let dirty = if self.dirty == Some(true) {
            "-dirty"
        } else {
            ""
        };
        format!("{} {}{dirty}", self.version, self.commit)
    }

    /// The dirty flag as written into results files: `true`, `false` or `unknown`.
    pub fn dirty_text(&self) -> &'static str {
        match self.dirty {
            Some(true) => "true",
            Some(false) => "false",
            None => "unknown",
        }
    }
}

static BUILD: OnceLock<Build> = OnceLock::new();

/// Sets this process's build identity (the first call wins; later ones are ignored).
pub fn set(build: Build) {
    let _ = BUILD.set(build);
}

/// This process's build identity: the one [`set`] was given, or [`Build::unknown`].
pub fn get() -> &'static Build {
    BUILD.get_or_init(Build::unknown)
}

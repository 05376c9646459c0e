//! The `consensus-mc` binary: the library's command line ([`consensus_mc::cli::main`]) with
//! the build's identity, which `build.rs` reads from git at build time. Only this package
//! has a build script, so a new commit recompiles these lines and relinks, nothing else.

use consensus_mc::build_info::Build;

fn main() -> std::process::ExitCode {
    consensus_mc::cli::main(Build {
        version: env!("CARGO_PKG_VERSION"),
        commit: env!("CONSENSUS_MC_COMMIT").to_string(),
        dirty: match env!("CONSENSUS_MC_DIRTY") {
            "true" => Some(true),
            "false" => Some(false),
            _ => None,
        },
        rustc: env!("CONSENSUS_MC_RUSTC").to_string(),
    })
}

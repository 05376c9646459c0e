//! The Monte-Carlo engine: sweep → runs in parallel → rows in run order → Arrow batches →
//! a partial stream → the final file (see `ARCHITECTURE.md`).

pub mod engine;
pub mod estimate;
pub mod provenance;
pub mod run;
pub mod stopping;

//! The Monte-Carlo engine: sweep → runs in parallel → rows in run order → Arrow batches →
//! a partial stream → the final file (see `ARCHITECTURE.md`).

pub mod cmaes;
pub mod convert;
pub mod engine;
pub mod ensemble;
pub mod estimate;
pub mod falsify;
pub mod lock;
pub mod plan;
pub mod provenance;
pub mod replay;
pub mod row;
pub mod run;
pub mod sensitivity;
pub mod stopping;
pub mod store;
pub mod tune;

//! # consensus-mc-core
//!
//! The simulator of consensus-mc, the crate every copy of the step loop is compiled in: the
//! shared vocabulary (`spec`, `real`, `fastmath`, `error`), the model (`graph`,
//! `uncertainty`, `design`, `problem`, `plant`, `controller`, `effects`), scenarios and their
//! validation (`scenario`), the theorems' conditions (`conditions`) and the sampled-data loop
//! (`sim`), with the few helpers they write files and text with (`io`, `json`, `text`,
//! `build_info`). Everything above it (sweeps, the engine, the store, the analysis, the
//! command line) is the `consensus-mc` crate, which re-exports these modules under the same
//! names: `consensus_mc::sim` is this crate's `sim`. A change above recompiles nothing here,
//! so not the step loop (ARCHITECTURE.md, "The compiled axes").

// Agent-indexed parallel arrays read better as `for i in 0..n` than as zips of four slices.
#![allow(clippy::needless_range_loop)]
// `!(a < b)` is how validation rejects NaN together with a failed bound.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod build_info;
pub mod conditions;
pub mod controller;
pub mod design;
pub mod effects;
pub mod error;
pub mod extension;
pub mod fastmath;
pub mod graph;
pub mod io;
pub mod json;
pub mod plant;
pub mod problem;
pub mod real;
pub mod scenario;
pub mod sim;
pub mod spec;
pub mod text;
pub mod uncertainty;

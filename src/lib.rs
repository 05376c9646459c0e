//! # consensus-mc
//!
//! A Monte-Carlo engine for the robust consensus law of Wang, Zuo & Wang (arXiv:2303.00505)
//! for second-order agents `dx/dt = v, dv/dt = b(t) u + tau(t)` on a directed graph with
//! velocity limits `v_min <= v <= v_max` and input limit `|u| <= u_max`.
//!
//! Main types:
//! - [`scenario::Scenario`]: one fully concrete run as plain data (JSON), and
//!   [`scenario::validate`] which turns it into a checked [`problem::Problem`];
//! - [`sim::simulate`]: the sampled-data closed loop, a pure function of the problem, returning
//!   [`sim::RunMetrics`] (and optionally a [`sim::Trace`]);
//! - [`conditions::evaluate`]: the theorems' inequalities, the fixed-time bound and the
//!   sampled-data allowance;
//! - [`design::Fractions`]: parameters placed as fractions of the admissible ranges;
//! - [`graph::Digraph`]: in-neighbour CSR graphs, with [`graph::structure`] and
//!   [`graph::facts`] facts;
//! - [`spec`]: the limits, laws and information shared by scenarios, problems and controllers;
//! - [`studies`]: the verbs built on the engine: the fair comparison, the falsifier, the
//!   sensitivity indices, the paper's simulation study ([`studies::reproduce`]).
//!
//! See `ARCHITECTURE.md` for the data flow and where each kind of change goes.

// Agent-indexed parallel arrays read better as `for i in 0..n` than as zips of four slices.
#![allow(clippy::needless_range_loop)]
// `!(a < b)` is how validation rejects NaN together with a failed bound.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod cli;
pub mod mc;
pub mod stats;
pub mod store;
pub mod studies;
pub mod sweep;

// The simulator and everything below it are the crate `consensus-mc-core` (`core/`), where
// every copy of the step loop is compiled; re-exported here under their own names.
pub use consensus_mc_core::{
    build_info, conditions, controller, design, effects, error, extension, fastmath, graph, io,
    json, plant, problem, real, scenario, sim, spec, uncertainty,
};
pub use consensus_mc_core::{
    for_each_baseline, for_each_effect, for_each_reference, for_each_switching, note,
};

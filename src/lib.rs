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
//! - [`reproduce`]: the paper's simulation study.
//!
//! See `ARCHITECTURE.md` for the data flow and where each kind of change goes.

// Agent-indexed parallel arrays read better as `for i in 0..n` than as zips of four slices.
#![allow(clippy::needless_range_loop)]
// `!(a < b)` is how validation rejects NaN together with a failed bound.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod build_info;
pub mod cli;
pub mod conditions;
pub mod controller;
pub mod design;
pub mod error;
pub mod fastmath;
pub mod graph;
pub mod io;
pub mod json;
pub mod mc;
pub mod plant;
pub mod plot;
pub mod problem;
pub mod real;
pub mod reproduce;
pub mod scenario;
pub mod sim;
pub mod spec;
pub mod sweep;
pub mod uncertainty;

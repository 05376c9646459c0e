//! The studies: the verbs built on the engine (`mc`) and the analysis, one module each. They
//! sit above both and nothing below reads them.
//!
//! - [`tune`]: `consensus-mc tune`, the fair comparison (a tuning budget per law, held-out
//!   evaluation, the report); [`cmaes`] is its search (and the falsifier's);
//! - [`falsify`]: `consensus-mc falsify`, an adversarial search for a counterexample;
//! - [`sensitivity`]: `consensus-mc sensitivity`, Sobol' indices from a Saltelli design;
//! - [`robustness`]: `consensus-mc robustness`, the report of one implementation effect per file;
//! - [`ensemble`]: `consensus-mc ensemble`, quantile bands over time of a variant's runs;
//! - [`replay`]: `consensus-mc replay`, one row of a results file simulated again with its trace;
//! - [`plan`]: `consensus-mc validate`, a sweep's estimate and first scenario;
//! - [`convert`]: `consensus-mc convert`, Arrow IPC ⇄ Parquet;
//! - [`reproduce`]: `consensus-mc reproduce`, the paper's simulation study.

pub mod cmaes;
pub mod convert;
pub mod ensemble;
pub mod falsify;
pub mod plan;
pub mod replay;
pub mod reproduce;
pub mod robustness;
pub mod sensitivity;
pub mod tune;

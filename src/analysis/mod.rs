//! Reading results back: summaries per group, paired comparisons, reports, regression checks.

pub mod chart;
pub mod check;
pub mod claims;
pub mod compare;
pub mod error;
pub mod figures;
pub mod regress;
pub mod report;
pub mod sensitivity;
pub mod sketch;
pub mod summary;
pub use consensus_mc_core::text;

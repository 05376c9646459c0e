//! Reading results back: summaries per group, paired comparisons, reports, regression checks.

pub mod check;
pub mod compare;
pub mod stats;
pub mod summary;
pub mod table;

//! The actuator's rate limit (`effects.rate_limit`, `docs/effects.md`): the applied input
//! moves at most `rate_limit h` per sample, from 0 before the first sample. A limit: it acts
//! after the actuator's dynamics (the lag).

use super::{AgentEffect, positive};

/// The largest change of the applied input per sample, `rate_limit h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimit {
    pub step: f64,
}

impl AgentEffect for RateLimit {
    fn compile(level: f64, h: f64) -> Result<Self, String> {
        Ok(RateLimit {
            step: positive(level)? * h,
        })
    }
    #[inline(always)]
    fn limit(&self, applied: f64, u: f64) -> f64 {
        let r = self.step;
        applied + (u - applied).clamp(-r, r)
    }
}

//! The actuator's first-order lag (`effects.actuator_lag`, `T_a` in s, `docs/effects.md`):
//! the applied input follows the computed one as `u_a <- u_a + (u - u_a)(1 - exp(-h / T_a))`
//! at each sample, from 0. In a sweep a lag of 0 is the effect off.

use super::{AgentEffect, LevelRange, positive};

/// The lag's gain per sample, `1 - exp(-h / T_a)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorLag {
    pub gain: f64,
}

impl AgentEffect for ActuatorLag {
    const LEVELS: LevelRange = LevelRange::POSITIVE_OR_OFF;
    fn compile(level: f64, h: f64) -> Result<Self, String> {
        Ok(ActuatorLag {
            gain: 1.0 - (-h / positive(level)?).exp(),
        })
    }
    #[inline(always)]
    fn actuate(&self, applied: f64, u: f64) -> f64 {
        applied + (u - applied) * self.gain
    }
}

//! Metrics of one run: one plain struct, the single source of a Monte-Carlo row.

use serde::Serialize;

/// How a run ended. A result, not an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Positions agree within `eps` at the end of the horizon.
    Converged,
    /// `max x - min x > eps` at the end of the horizon.
    NotConverged,
    /// A state became NaN or infinite; the run stopped there.
    NonFinite,
}

impl Outcome {
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Converged => "converged",
            Outcome::NotConverged => "not_converged",
            Outcome::NonFinite => "non_finite",
        }
    }
}

/// Everything measured on one run. State samples are `k = 0..K`, control samples `k = 0..K-1`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMetrics {
    pub outcome: Outcome,
    /// Time of the first non-finite state, if any.
    pub nonfinite_time: Option<f64>,
    /// With `D_k = max_i x_i - min_i x_i`: time of the first sample after the last one with
    /// `D > eps`; 0 if `D` never exceeds `eps`; `None` if `D_K > eps`.
    pub consensus_time: Option<f64>,
    /// `D_K`.
    pub final_disagreement: f64,
    /// `D_0`; `None` if the initial state is not finite.
    pub initial_disagreement: Option<f64>,
    /// Time to reduce the disagreement tenfold: `k h` for the first state sample `k` from
    /// which `D_j <= D_0 / 10` for every later sample `j` (the consensus time's convention);
    /// 0 if `D` never exceeds `D_0 / 10`; `None` (right-censored) if `D_K > D_0 / 10`, or the
    /// run went non-finite.
    pub t10: Option<f64>,
    /// The same with `D_0 / 100`.
    pub t100: Option<f64>,
    /// Integral of `D` over `[0, T]` by the trapezoid rule on the state samples,
    /// `h (sum_{k=0..K} D_k - (D_0 + D_K) / 2)`; `None` for a non-finite run.
    pub iae: Option<f64>,
    /// `D` at the state sample `floor(K/4)` (`t = T/4` up to one step); `None` if the run
    /// stopped before it.
    pub d_quarter: Option<f64>,
    /// `D` at the state sample `floor(K/2)`.
    pub d_half: Option<f64>,
    /// `D` at the state sample `floor(3K/4)`.
    pub d_three_quarters: Option<f64>,
    /// The steady-state disagreement: the mean of `D_k` over the last tenth of the horizon,
    /// the state samples `k = K - floor(K/10), ..., K`; `None` for a run that went non-finite
    /// or stopped before `K`.
    pub disagreement_tail: Option<f64>,
    pub v_lo: f64,
    pub v_hi: f64,
    pub peak_abs_v: f64,
    /// `max(0, v_hi - v_max, v_min - v_lo)`.
    pub v_excess: f64,
    /// `v_excess <= h a_max`, the sampled-data allowance.
    pub v_within_allowance: bool,
    pub peak_abs_u: f64,
    /// `max(0, peak_abs_u - u_max)`.
    pub u_excess: f64,
    /// Total variation of `u` per agent per second, `sum_i sum_k |u_{i,k+1} - u_{i,k}| / (n T)`.
    pub chattering: f64,
    /// Sign changes of `u` (`u_{k+1} u_k < 0`) per agent per second.
    pub switch_rate: f64,
    /// First time after which every `|e_i| <= delta` at the control samples; `None` if the
    /// last control sample is outside the band.
    pub sliding_time: Option<f64>,
    /// The band `delta` used for `sliding_time`.
    pub sliding_band: f64,
    /// `h a_max`.
    pub allowance: f64,
    /// `max_i |v_i - v_r|` at the last state sample.
    pub final_speed_error: f64,
    /// `h sum_k sum_i u_{i,k}^2`.
    pub control_energy: f64,
    /// Lyapunov function `V` of Theorem 1's proof at the first control sample of the final
    /// sliding phase (the sample at `sliding_time`); `None` if not tracked or never sliding.
    pub lyapunov_at_sliding: Option<f64>,
    /// `V` at the last control sample.
    pub lyapunov_final: Option<f64>,
    /// Largest rise `max_{k1 <= k2} V_k2 - V_k1` over control samples after the sliding
    /// time (the theory says 0; sampling may not).
    pub lyapunov_max_rise: Option<f64>,
    /// Control samples simulated (`K`, or fewer when the run stopped on a non-finite state).
    pub steps: usize,
    /// The metrics of the accumulators that name a column (`sim::acc`, ARCHITECTURE.md "A
    /// new metric"): their keys follow `steps` in JSON, their columns follow the written-out
    /// ones in results files.
    #[serde(flatten)]
    pub measured: super::acc::Measured,
}

/// The metrics as a readable two-column table.
pub fn render(m: &RunMetrics) -> String {
    use std::fmt::Write;
    let opt = |x: Option<f64>| {
        x.map(|v| format!("{v:.6}"))
            .unwrap_or_else(|| "none".into())
    };
    let mut s = String::new();
    let mut row = |k: &str, v: String| {
        let _ = writeln!(s, "{k:<26} {v}");
    };
    row("outcome", m.outcome.as_str().into());
    if let Some(t) = m.nonfinite_time {
        row("nonfinite_time (s)", format!("{t:.6}"));
    }
    row("consensus_time (s)", opt(m.consensus_time));
    row(
        "final_disagreement",
        format!("{:.6e}", m.final_disagreement),
    );
    let sci = |x: Option<f64>| {
        x.map(|v| format!("{v:.6e}"))
            .unwrap_or_else(|| "none".into())
    };
    row("initial_disagreement", sci(m.initial_disagreement));
    row(
        "t10 / t100 (s)",
        format!("{} / {}", opt(m.t10), opt(m.t100)),
    );
    row("iae (D dt)", sci(m.iae));
    row(
        "D at T/4, T/2, 3T/4",
        format!(
            "{} / {} / {}",
            sci(m.d_quarter),
            sci(m.d_half),
            sci(m.d_three_quarters)
        ),
    );
    row("disagreement_tail", sci(m.disagreement_tail));
    row("v_lo / v_hi", format!("{:.6} / {:.6}", m.v_lo, m.v_hi));
    row("peak_abs_v", format!("{:.6}", m.peak_abs_v));
    row(
        "v_excess",
        format!(
            "{:.3e} ({} allowance h a_max = {:.3e})",
            m.v_excess,
            if m.v_within_allowance {
                "within"
            } else {
                "BEYOND"
            },
            m.allowance
        ),
    );
    row(
        "peak_abs_u / u_excess",
        format!("{:.6} / {:.3e}", m.peak_abs_u, m.u_excess),
    );
    row("chattering (1/s)", format!("{:.3}", m.chattering));
    row("switch_rate (1/s)", format!("{:.3}", m.switch_rate));
    row(
        "sliding_time (s)",
        format!("{} (band {:.3e})", opt(m.sliding_time), m.sliding_band),
    );
    row("final_speed_error", format!("{:.3e}", m.final_speed_error));
    row("control_energy", format!("{:.6}", m.control_energy));
    if m.lyapunov_final.is_some() {
        row("lyapunov V at sliding", opt(m.lyapunov_at_sliding));
        row("lyapunov V final", opt(m.lyapunov_final));
        row(
            "lyapunov max rise",
            m.lyapunov_max_rise
                .map(|v| format!("{v:.3e}"))
                .unwrap_or_else(|| "none".into()),
        );
    }
    row("steps", m.steps.to_string());
    s
}

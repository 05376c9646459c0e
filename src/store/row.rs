//! One Monte-Carlo row per (run, variant): the drawn facts of the scenario, the variant's
//! conditions and every field of [`RunMetrics`]. The column list below is the single source
//! of the Arrow schema, of the record batches and of the schema documentation
//! (`docs/schema.md`, checked by a test).

use std::sync::Arc;

use arrow_array::{
    ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::{ArrowError, DataType, Field, Schema};

use crate::design::Fractions;
use crate::graph::facts::GraphFacts;
use crate::sim::{Measured, RunMetrics};
use crate::spec::{LawSpec, ReferenceKind, SwitchingSpec};

/// What a row knows about its scenario and variant. Sections are `None` when the run could not
/// be drawn (`invalid_scenario`) or the variant's scenario was rejected.
#[derive(Debug, Clone, Default)]
pub struct Row {
    pub run: u64,
    pub grid_point: u32,
    pub replicate: u32,
    /// The sweep's seed and the replicate's first stream number (`64 * replicate`).
    pub seed: u64,
    pub stream_base: u64,
    pub horizon: f64,
    pub variant: String,
    /// The variant's label as written in the sweep file (before grid expansion).
    pub variant_base: String,
    pub law: String,
    pub reference: String,
    pub switching: String,
    pub switching_phi: Option<f64>,
    pub information: String,
    pub graph_family: Option<String>,
    pub graph: Option<GraphFacts>,
    pub b_kind: Option<String>,
    pub tau_kind: Option<String>,
    pub limits: Option<crate::scenario::Limits>,
    pub fractions: Option<Fractions>,
    /// Which parameters the variant took as absolute values (their `frac_*` are null).
    pub absolute: crate::sweep::GainForms,
    pub params: Option<Params>,
    pub covariates: Option<Covariates>,
    pub conditions: Option<CondSummary>,
    /// `converged`, `not_converged`, `non_finite`, `invalid_scenario` or `panicked`.
    pub outcome: String,
    pub metrics: Option<RunMetrics>,
    pub message: Option<String>,
    /// The run's implementation effects (sweeps with `[effects]`; `None` otherwise or when
    /// the run could not be drawn).
    pub effects: Option<EffectFacts>,
}

/// The effects of a run as drawn, and the delays realised on its edges.
#[derive(Debug, Clone, Default)]
pub struct EffectFacts {
    pub spec: crate::spec::EffectsSpec,
    pub mean_delay: f64,
    pub max_delay: u32,
}

/// Parameter values placed from the fractions.
#[derive(Debug, Clone, Copy, Default)]
pub struct Params {
    pub m: f64,
    pub alpha_min: f64,
    pub alpha_max: f64,
    pub z_min: f64,
    pub z_max: f64,
    pub k_min: f64,
    pub k_max: f64,
    pub gamma_min: f64,
    pub gamma_max: f64,
}

/// Drawn facts of a run a statistician splits by (shared by its variants).
#[derive(Debug, Clone, Copy, Default)]
pub struct Covariates {
    pub initial_disagreement: f64,
    pub graph_p: Option<f64>,
    pub graph_extra: Option<u64>,
    /// Agents per realisation kind: constant, sines, switching, adversarial.
    pub b_counts: [u64; 4],
    pub tau_counts: [u64; 4],
}

/// The variant's conditions in one line.
#[derive(Debug, Clone, Default)]
pub struct CondSummary {
    pub result: String,
    pub proven: bool,
    pub graph_holds: bool,
    /// `None` for a baseline: no theorem of the paper covers it.
    pub all_hold: Option<bool>,
    /// Smallest margin `rhs - lhs` over the inequalities, relative to `|rhs|`.
    pub min_rel_margin: f64,
    /// The fixed-time bound from the run's `e_i(0)` and the paper's worst case
    /// (`conditions::FixedTime`; `None` where no bound exists).
    pub fixed_time_bound: Option<f64>,
    pub fixed_time_bound_worst: Option<f64>,
}

macro_rules! columns {
    ($( $name:ident : $kind:ident = |$r:ident| $e:expr , $doc:literal ;)*) => {
        /// The columns' fields.
        fn base_fields() -> Vec<Field> {
            vec![$( columns!(@field $kind, stringify!($name)) ),*]
        }
        /// The columns of `rows`.
        fn base_arrays(rows: &[Row]) -> Vec<ArrayRef> {
            vec![$( columns!(@build $kind, rows, |$r: &Row| $e) ),*]
        }
        /// `(name, Arrow type, nullable, description)` of every column.
        pub const COLUMNS: &[(&str, &str, bool, &str)] = &[$( (stringify!($name), columns!(@tname $kind), columns!(@null $kind), $doc) ),*];
    };
    (effects: $( $name:ident : $kind:ident = |$r:ident| $e:expr , $doc:literal ;)*) => {
        fn effect_fields() -> Vec<Field> {
            vec![$( columns!(@field $kind, stringify!($name)) ),*]
        }
        fn effect_arrays(rows: &[Row]) -> Vec<ArrayRef> {
            vec![$( columns!(@build $kind, rows, |$r: &Row| $e) ),*]
        }
        /// The columns a sweep with `[effects]` adds after [`COLUMNS`].
        pub const EFFECT_COLUMNS: &[(&str, &str, bool, &str)] = &[$( (stringify!($name), columns!(@tname $kind), columns!(@null $kind), $doc) ),*];
    };
    (@field U64, $n:expr) => { Field::new($n, DataType::UInt64, false) };
    (@field U32, $n:expr) => { Field::new($n, DataType::UInt32, false) };
    (@field Str, $n:expr) => { Field::new($n, DataType::Utf8, false) };
    (@field OStr, $n:expr) => { Field::new($n, DataType::Utf8, true) };
    (@field OF64, $n:expr) => { Field::new($n, DataType::Float64, true) };
    (@field OU64, $n:expr) => { Field::new($n, DataType::UInt64, true) };
    (@field OBool, $n:expr) => { Field::new($n, DataType::Boolean, true) };
    (@tname U64) => { "UInt64" }; (@tname U32) => { "UInt32" }; (@tname Str) => { "Utf8" };
    (@tname OStr) => { "Utf8" }; (@tname OF64) => { "Float64" }; (@tname OU64) => { "UInt64" };
    (@tname OBool) => { "Boolean" };
    (@null U64) => { false }; (@null U32) => { false }; (@null Str) => { false };
    (@null OStr) => { true }; (@null OF64) => { true }; (@null OU64) => { true }; (@null OBool) => { true };
    (@build U64, $rows:expr, $f:expr) => { Arc::new(UInt64Array::from_iter_values($rows.iter().map($f))) };
    (@build U32, $rows:expr, $f:expr) => { Arc::new(UInt32Array::from_iter_values($rows.iter().map($f))) };
    (@build Str, $rows:expr, $f:expr) => { Arc::new(StringArray::from_iter_values($rows.iter().map($f))) };
    (@build OStr, $rows:expr, $f:expr) => { Arc::new(StringArray::from_iter($rows.iter().map($f))) };
    (@build OF64, $rows:expr, $f:expr) => { Arc::new(Float64Array::from_iter($rows.iter().map($f))) };
    (@build OU64, $rows:expr, $f:expr) => { Arc::new(UInt64Array::from_iter($rows.iter().map($f))) };
    (@build OBool, $rows:expr, $f:expr) => { Arc::new(BooleanArray::from($rows.iter().map($f).collect::<Vec<Option<bool>>>())) };
}

fn m<T>(r: &Row, f: impl Fn(&RunMetrics) -> T) -> Option<T> {
    r.metrics.as_ref().map(f)
}
fn gf<T>(r: &Row, f: impl Fn(&GraphFacts) -> T) -> Option<T> {
    r.graph.as_ref().map(f)
}
fn cv<T>(r: &Row, f: impl Fn(&Covariates) -> T) -> Option<T> {
    r.covariates.as_ref().map(f)
}

columns! {
    run: U64 = |r| r.run, "run index i (grid point i / runs, replicate i % runs); determines the scenario";
    grid_point: U32 = |r| r.grid_point, "grid point (product of the sweep's list-valued keys, first key slowest; with grid = \"zip\", the lists' common index)";
    replicate: U32 = |r| r.replicate, "replicate within the grid point; keys the random streams";
    seed: U64 = |r| r.seed, "the sweep's master seed: the key of every random stream of the run, ChaCha8Rng::seed_from_u64(seed)";
    stream_base: U64 = |r| r.stream_base, "64 * replicate: component c of the run draws from stream stream_base + c (0 limits, 1 plant, 2 graph, 3 uncertainty, 4 design, 5 initial state, 6 gains, 7 effect levels, 8 effects in the loop; docs/sweep.md, Seeding)";
    horizon: OF64 = |r| Some(r.horizon), "simulated time T, s: the censoring time of consensus_time";
    variant: Str = |r| r.variant.as_str(), "variant label from the sweep file";
    variant_base: Str = |r| r.variant_base.as_str(), "the variant's label as written in the sweep file (the entry a grid inside a variant expanded; equal to variant otherwise)";
    law: Str = |r| r.law.as_str(), "control law: paper, {baselines}";
    reference: Str = |r| r.reference.as_str(), "reference velocity of the paper's law: {references} (linear is the ablation; - for a baseline)";
    switching: Str = |r| r.switching.as_str(), "switching term: {switching}";
    switching_phi: OF64 = |r| r.switching_phi, "boundary-layer width phi (implicit: h b_min max alpha_i)";
    information: Str = |r| r.information.as_str(), "measurements the law uses";
    graph_family: OStr = |r| r.graph_family.clone(), "graph family the graph was drawn from";
    n: OU64 = |r| gf(r, |g| g.n as u64), "agents";
    edges: OU64 = |r| gf(r, |g| g.edges as u64), "edges (a_ij > 0)";
    edge_density: OF64 = |r| gf(r, |g| if g.n > 1 { g.edges as f64 / (g.n * (g.n - 1)) as f64 } else { 0.0 }), "edges / (n (n - 1)): the realised edge probability";
    graph_p: OF64 = |r| cv(r, |c| c.graph_p).flatten(), "edge probability p drawn for the graph family (null if the sweep gives extra or neither)";
    graph_extra: OU64 = |r| cv(r, |c| c.graph_extra).flatten(), "number of extra edges drawn for the graph family (null unless the sweep gives extra)";
    strongly_connected: OBool = |r| gf(r, |g| g.strongly_connected), "Assumption 2";
    has_spanning_tree: OBool = |r| gf(r, |g| g.has_spanning_tree), "Theorem 4's graph hypothesis";
    source_components: OU64 = |r| gf(r, |g| g.source_components as u64), "strongly connected components without incoming edges";
    components: OU64 = |r| gf(r, |g| g.components as u64), "strongly connected components";
    max_in_degree: OF64 = |r| gf(r, |g| g.max_in_degree), "max_i d_i";
    mean_in_degree: OF64 = |r| gf(r, |g| g.mean_in_degree), "mean in-degree";
    min_in_degree: OF64 = |r| gf(r, |g| g.min_in_degree), "min_i d_i";
    spectra_computed: OBool = |r| gf(r, |g| g.spectra_computed), "dense spectra computed (n <= spectrum_limit)";
    algebraic_connectivity: OF64 = |r| gf(r, |g| g.algebraic_connectivity).flatten(), "min Re(lambda) over the non-zero eigenvalues of L";
    spectral_radius: OF64 = |r| gf(r, |g| g.spectral_radius).flatten(), "max |lambda| of L";
    omega_min: OF64 = |r| gf(r, |g| g.omega_min).flatten(), "smallest entry of the left null vector omega of L (Lemma 1), sum 1";
    omega_residual: OF64 = |r| gf(r, |g| g.omega_residual).flatten(), "||omega L||_inf";
    thm4_blocks_m_matrix: OBool = |r| gf(r, |g| g.thm4_blocks_m_matrix).flatten(), "every L_ll, l >= 2, of eq. (Perron) is a nonsingular M-matrix";
    b_kind: OStr = |r| r.b_kind.clone(), "realisation kind of b_i(t) (mixed if agents differ)";
    tau_kind: OStr = |r| r.tau_kind.clone(), "realisation kind of tau_i(t) (mixed if agents differ)";
    n_constant_b: OU64 = |r| cv(r, |c| c.b_counts[0]), "agents whose b_i(t) is constant";
    n_sines_b: OU64 = |r| cv(r, |c| c.b_counts[1]), "agents whose b_i(t) is a sine";
    n_switching_b: OU64 = |r| cv(r, |c| c.b_counts[2]), "agents whose b_i(t) switches";
    n_adversarial_b: OU64 = |r| cv(r, |c| c.b_counts[3]), "agents with the adversarial b_i = b_min";
    n_constant_tau: OU64 = |r| cv(r, |c| c.tau_counts[0]), "agents whose tau_i(t) is constant";
    n_sines_tau: OU64 = |r| cv(r, |c| c.tau_counts[1]), "agents whose tau_i(t) is a sine";
    n_switching_tau: OU64 = |r| cv(r, |c| c.tau_counts[2]), "agents whose tau_i(t) switches";
    n_adversarial_tau: OU64 = |r| cv(r, |c| c.tau_counts[3]), "agents with the adversarial tau_i = tau_max sgn(v_i - v_r)";
    initial_disagreement: OF64 = |r| cv(r, |c| c.initial_disagreement), "D(0) = max x_i(0) - min x_i(0)";
    v_min: OF64 = |r| r.limits.as_ref().map(|l| l.v_min), "velocity lower bound";
    v_max: OF64 = |r| r.limits.as_ref().map(|l| l.v_max), "velocity upper bound";
    u_max: OF64 = |r| r.limits.as_ref().map(|l| l.u_max), "input bound";
    b_min: OF64 = |r| r.limits.as_ref().map(|l| l.b_min), "known lower bound of b_i";
    b_max: OF64 = |r| r.limits.as_ref().map(|l| l.b_max), "known upper bound of b_i";
    tau_max: OF64 = |r| r.limits.as_ref().map(|l| l.tau_max), "known bound of |tau_i|";
    frac_alpha: OF64 = |r| r.fractions.filter(|_| !r.absolute.alpha).map(|f| f.alpha), "alpha's position in (tau_max/b_min, u_max) (null when alpha is given as a value, [gains])";
    frac_m: OF64 = |r| r.fractions.filter(|_| !r.absolute.m).map(|f| f.m), "m as a fraction of (v_max - v_min)/2 (null when given as a value)";
    frac_z: OF64 = |r| r.fractions.filter(|_| !r.absolute.z).map(|f| f.z), "z as a fraction of its bound (null when given as a value)";
    frac_k: OF64 = |r| r.fractions.filter(|_| !r.absolute.k).map(|f| f.k), "k_i as a fraction of its bound (> 1: outside the proven region; null when given as a value)";
    gamma: OF64 = |r| if r.absolute.gamma { r.params.filter(|p| p.gamma_min == p.gamma_max).map(|p| p.gamma_min) } else { r.fractions.map(|f| f.gamma) }, "exponent gamma of eq. (sigma) (null if agents differ: gamma_min, gamma_max)";
    m: OF64 = |r| r.params.map(|p| p.m), "m";
    alpha_min: OF64 = |r| r.params.map(|p| p.alpha_min), "min_i alpha_i";
    alpha_max: OF64 = |r| r.params.map(|p| p.alpha_max), "max_i alpha_i";
    z_min: OF64 = |r| r.params.map(|p| p.z_min), "min_i z_i";
    z_max: OF64 = |r| r.params.map(|p| p.z_max), "max_i z_i";
    k_min: OF64 = |r| r.params.map(|p| p.k_min), "min_i k_i";
    k_max: OF64 = |r| r.params.map(|p| p.k_max), "max_i k_i";
    gamma_min: OF64 = |r| r.params.map(|p| p.gamma_min), "min_i gamma_i";
    gamma_max: OF64 = |r| r.params.map(|p| p.gamma_max), "max_i gamma_i";
    result: OStr = |r| r.conditions.as_ref().map(|c| c.result.clone()), "the paper's result covering this variant";
    proven: OBool = |r| r.conditions.as_ref().map(|c| c.proven), "false for unproven extensions and non-sign switching";
    graph_hypothesis_holds: OBool = |r| r.conditions.as_ref().map(|c| c.graph_holds), "the result's graph hypothesis holds";
    conditions_hold: OBool = |r| r.conditions.as_ref().and_then(|c| c.all_hold), "every parameter condition and the graph hypothesis hold (null for a baseline: no theorem)";
    min_rel_margin: OF64 = |r| r.conditions.as_ref().map(|c| c.min_rel_margin), "smallest (rhs - lhs) / |rhs| over the conditions (< 0: one fails)";
    fixed_time_bound: OF64 = |r| r.conditions.as_ref().and_then(|c| c.fixed_time_bound), "max_i (T_i1 + T_i2) from e_i(0), s";
    fixed_time_bound_worst: OF64 = |r| r.conditions.as_ref().and_then(|c| c.fixed_time_bound_worst), "the paper's worst-case bound, s";
    allowance: OF64 = |r| m(r, |m| m.allowance), "sampled-data allowance h a_max";
    outcome: Str = |r| r.outcome.as_str(), "converged, not_converged, non_finite, invalid_scenario, panicked";
    nonfinite_time: OF64 = |r| m(r, |m| m.nonfinite_time).flatten(), "time of the first non-finite state, s";
    consensus_time: OF64 = |r| m(r, |m| m.consensus_time).flatten(), "first sample after the last with max x - min x > eps, s; null if D(T) > eps";
    final_disagreement: OF64 = |r| m(r, |m| m.final_disagreement), "D(T) = max x - min x at the end";
    t10: OF64 = |r| m(r, |m| m.t10).flatten(), "first sample time from which D <= D(0)/10 for the rest of the run, s; null if D(T) > D(0)/10 (right-censored at the horizon) or non-finite";
    t100: OF64 = |r| m(r, |m| m.t100).flatten(), "the same with D(0)/100, s; null if D(T) > D(0)/100 or non-finite";
    iae: OF64 = |r| m(r, |m| m.iae).flatten(), "integral of D(t) over [0, T], trapezoid rule on the state samples; null if non-finite";
    d_quarter: OF64 = |r| m(r, |m| m.d_quarter).flatten(), "D at the state sample floor(K/4), t = T/4 to one step; null if the run stopped before";
    d_half: OF64 = |r| m(r, |m| m.d_half).flatten(), "D at the state sample floor(K/2); null if the run stopped before";
    d_three_quarters: OF64 = |r| m(r, |m| m.d_three_quarters).flatten(), "D at the state sample floor(3K/4); null if the run stopped before";
    disagreement_tail: OF64 = |r| m(r, |m| m.disagreement_tail).flatten(), "steady-state disagreement: the mean of D over the last tenth of the horizon, state samples K - floor(K/10) to K; null if the run went non-finite or stopped before K";
    v_lo: OF64 = |r| m(r, |m| m.v_lo), "smallest sampled velocity";
    v_hi: OF64 = |r| m(r, |m| m.v_hi), "largest sampled velocity";
    peak_abs_v: OF64 = |r| m(r, |m| m.peak_abs_v), "max |v|";
    v_excess: OF64 = |r| m(r, |m| m.v_excess), "max(0, v_hi - v_max, v_min - v_lo)";
    v_within_allowance: OBool = |r| m(r, |m| m.v_within_allowance), "v_excess <= h a_max";
    peak_abs_u: OF64 = |r| m(r, |m| m.peak_abs_u), "max |u|";
    u_excess: OF64 = |r| m(r, |m| m.u_excess), "max(0, peak |u| - u_max)";
    chattering: OF64 = |r| m(r, |m| m.chattering), "total variation of u per agent per second";
    switch_rate: OF64 = |r| m(r, |m| m.switch_rate), "sign changes of u per agent per second";
    sliding_time: OF64 = |r| m(r, |m| m.sliding_time).flatten(), "first time after which every |e_i| <= delta, s";
    sliding_band: OF64 = |r| m(r, |m| m.sliding_band), "delta";
    final_speed_error: OF64 = |r| m(r, |m| m.final_speed_error), "max_i |v_i(T) - v_r|";
    control_energy: OF64 = |r| m(r, |m| m.control_energy), "h sum_k sum_i u^2";
    lyapunov_at_sliding: OF64 = |r| m(r, |m| m.lyapunov_at_sliding).flatten(), "V of Theorem 1's proof at the sliding time";
    lyapunov_final: OF64 = |r| m(r, |m| m.lyapunov_final).flatten(), "V at the last control sample";
    lyapunov_max_rise: OF64 = |r| m(r, |m| m.lyapunov_max_rise).flatten(), "largest rise of V after the sliding time";
    steps: OU64 = |r| m(r, |m| m.steps as u64), "control samples simulated";
    message: OStr = |r| r.message.clone(), "why a run is invalid_scenario or panicked";
}

fn fx<T>(r: &Row, f: impl Fn(&EffectFacts) -> Option<T>) -> Option<T> {
    r.effects.as_ref().and_then(f)
}

/// The effect columns: those of the network, then one per effect of the list
/// [`crate::for_each_effect`] (its level as given, null: none), then `world`.
macro_rules! effect_columns {
    ($(
        $(#[$doc:meta])*
        $kind:ident $name:ident { column: $column:literal, },
    )*) => {
        columns! { effects:
            delay: OF64 = |r| fx(r, |e| e.spec.delay.as_ref().map(|d| d.samples)), "communication delay drawn for the run, samples (the largest with delay_per_edge = uniform; null: none)";
            delay_per_edge: OStr = |r| fx(r, |e| e.spec.delay.as_ref().map(|d| if d.per_edge == crate::spec::DelayPerEdge::Uniform { "uniform".to_string() } else { "constant".to_string() })), "constant (every edge the delay) or uniform (each edge drawn in 0..=delay)";
            mean_delay: OF64 = |r| fx(r, |e| Some(e.mean_delay)), "mean delay over the run's edges, samples (0 without a delay)";
            max_delay: OU64 = |r| fx(r, |e| Some(e.max_delay as u64)), "largest delay over the run's edges, samples";
            p_loss: OF64 = |r| fx(r, |e| e.spec.p_loss.or(e.spec.gilbert_elliott.map(|g| g.mean_loss()))), "probability that a message is lost, per edge and sample (with loss_model = gilbert_elliott its long-run rate; null: none)";
            loss_model: OStr = |r| fx(r, |e| if e.spec.gilbert_elliott.is_some() { Some("gilbert_elliott".to_string()) } else { e.spec.p_loss.map(|_| "iid".to_string()) }), "iid (each message lost independently with p_loss) or gilbert_elliott (a two-state channel per edge); null: no loss";
            loss_burst: OF64 = |r| fx(r, |e| e.spec.gilbert_elliott.map(|g| g.mean_burst())), "mean length of a Gilbert-Elliott bad spell, 1 / p_bad_good, samples (null: i.i.d. or no loss)";
            noise_kind: OStr = |r| fx(r, |e| e.spec.noise.as_ref().map(|n| n.kind.name().to_string())), "gaussian (levels are standard deviations) or uniform (half-widths); null: no noise";
            noise_position: OF64 = |r| fx(r, |e| e.spec.noise.as_ref().map(|n| n.position)), "noise level on the agent's own position";
            noise_velocity: OF64 = |r| fx(r, |e| e.spec.noise.as_ref().map(|n| n.velocity)), "noise level on the agent's own velocity";
            noise_received: OF64 = |r| fx(r, |e| e.spec.noise.as_ref().map(|n| n.received)), "noise level on each received position";
            noise_scale: OStr = |r| fx(r, |e| e.spec.noise.as_ref().map(|_| e.spec.noise_scale.name().to_string())), "sample (the noise levels are each sample's standard deviation or half-width) or density (levels per sqrt(s): each sample's level is level / sqrt(h))";
            quantiser: OStr = |r| fx(r, |e| e.spec.quantisation.map(|q| q.name().to_string())), "quantiser of transmitted positions: uniform or logarithmic (null: none)";
            quantisation_level: OF64 = |r| fx(r, |e| e.spec.quantisation.map(|q| q.level())), "the uniform quantiser's step or the logarithmic quantiser's ratio";
            $($name: OF64 = |r| fx(r, |e| e.spec.$name), $column;)*
            world: OStr = |r| fx(r, |e| Some(e.spec.world.name().to_string())), "what the plant saw of b and tau between samples: held (their values at the sample) or continuous (the signals inside the step)";
        }
    };
}

crate::for_each_effect!(effect_columns);

/// The Arrow schema of a results file (without metadata): [`COLUMNS`], then with `effects`
/// (a sweep with `[effects]`) [`EFFECT_COLUMNS`]. A sweep without effects writes exactly the
/// columns it wrote before effects existed.
pub fn schema(effects: bool) -> Schema {
    let mut f = base_fields();
    f.extend(measured_fields());
    if effects {
        f.extend(effect_fields());
    }
    Schema::new(f)
}

/// Rows → one record batch of `schema` (from [`schema`]: with the effect columns or not).
pub fn batch(rows: &[Row], schema: Arc<Schema>) -> Result<RecordBatch, ArrowError> {
    let mut cols = base_arrays(rows);
    cols.extend(measured_arrays(rows));
    if schema.fields().len() > COLUMNS.len() + Measured::COLUMNS.len() {
        cols.extend(effect_arrays(rows));
    }
    RecordBatch::try_new(schema, cols)
}

/// The columns of the step loop's accumulators that name one ([`Measured::COLUMNS`], from the
/// list `accumulators!` of `sim::acc`), after [`COLUMNS`]: `Float64`, null where the run has
/// no metrics.
fn measured_fields() -> Vec<Field> {
    Measured::COLUMNS
        .iter()
        .map(|(name, _)| Field::new(*name, DataType::Float64, true))
        .collect()
}

fn measured_arrays(rows: &[Row]) -> Vec<ArrayRef> {
    let values: Vec<Option<Vec<f64>>> = rows
        .iter()
        .map(|r| r.metrics.as_ref().map(|m| m.measured.values()))
        .collect();
    (0..Measured::COLUMNS.len())
        .map(|j| {
            Arc::new(Float64Array::from_iter(
                values.iter().map(|v| v.as_ref().map(|v| v[j])),
            )) as ArrayRef
        })
        .collect()
}

/// A column's description with the names of the laws, references and switching terms filled
/// in from their lists (`{baselines}`, `{references}`, `{switching}`), so that no list is
/// written out twice.
fn with_names(doc: &str) -> String {
    let references: Vec<&str> = ReferenceKind::ALL.iter().map(|r| r.name()).collect();
    doc.replace("{baselines}", &LawSpec::BASELINES.join(", "))
        .replace("{references}", &references.join(", "))
        .replace("{switching}", &SwitchingSpec::ALL.join(", "))
}

/// The schema documentation as a Markdown table.
pub fn schema_markdown() -> String {
    let mut s = String::from(
        "# Results schema\n\nOne row per (run, variant). Written by `consensus-mc run`; generated from `src/store/row.rs` \
(a test checks this file is current). Strings are plain `Utf8`.\n\n\
The categorical columns (`variant`, `outcome`, `graph_family`, ...) stay plain strings rather than Arrow \
dictionaries: Parquet already dictionary-encodes every string column page by page (its writer's default), and \
the Arrow IPC file's zstd compression takes repeated labels down to a few bytes per batch, so a dictionary type \
would save little while changing the schema every reader and the bit-for-bit `replay` and `merge` checks see \
(a column's dictionary differs from batch to batch and from shard to shard).\n\n| column | type | nullable | meaning |\n|---|---|---|---|\n",
    );
    for (name, ty, null, doc) in COLUMNS {
        s.push_str(&format!(
            "| `{name}` | {ty} | {} | {} |\n",
            if *null { "yes" } else { "no" },
            with_names(doc)
        ));
    }
    for (name, doc) in Measured::COLUMNS {
        s.push_str(&format!("| `{name}` | Float64 | yes | {doc} |\n"));
    }
    s.push_str(
        "\n## Implementation effects\n\nA sweep with an `[effects]` table (`docs/effects.md`) adds these columns after the ones above; \
a sweep without one writes none of them, so its file is what it was before effects existed.\n\n\
| column | type | nullable | meaning |\n|---|---|---|---|\n",
    );
    for (name, ty, null, doc) in EFFECT_COLUMNS {
        s.push_str(&format!(
            "| `{name}` | {ty} | {} | {doc} |\n",
            if *null { "yes" } else { "no" }
        ));
    }
    s
}

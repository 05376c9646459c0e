//! The sweep file as written (serde + toml): the raw form, before validation. Values that may
//! be fixed, a grid axis or a distribution are kept as spanned TOML values so that errors can
//! give their line; [`super::Sweep::from_spec`] checks and compiles them.

use serde::Deserialize;
use toml::Spanned;

use crate::scenario::ReferenceKind;

/// A value that may be fixed, a list (grid axis) or a distribution (see [`super::param`]).
pub type V = Spanned<toml::Value>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Name of the sweep: the default output is `results/<name>.arrow`. Letters, digits, `_`, `-`.
    pub name: String,
    /// Master seed of every random stream.
    pub seed: u64,
    /// Runs per grid point (the grid is the product of every list-valued key). Left out in a
    /// sweep with `[stopping]`, whose `max_runs` is the cap.
    #[serde(default)]
    pub runs: Option<usize>,
    /// Sampling period `h`, seconds.
    pub step: f64,
    /// Simulated time `T`, seconds (a multiple of `step`).
    pub horizon: f64,
    #[serde(default)]
    pub tolerances: TolSpec,
    /// Rows per record batch (rounded down to whole runs, at least one run). Default 1024.
    /// Part of the output's bytes, so part of the sweep.
    #[serde(default)]
    pub batch_rows: Option<usize>,
    /// Dense spectra of `L` (O(n^3)) only up to this many agents. Default 500.
    #[serde(default)]
    pub spectrum_limit: Option<usize>,
    /// Track the Lyapunov function of Theorem 1 (tanh reference, strongly connected graphs with
    /// spectra). Default true.
    #[serde(default)]
    pub lyapunov: Option<bool>,
    /// `fast` (default) or `exact` (libm everywhere), see `crate::fastmath`.
    #[serde(default)]
    pub math: crate::fastmath::MathMode,
    /// Added to every replicate number: replicate `r` draws from streams
    /// `64 (replicate_offset + r) + c`. Default 0; `consensus-mc tune` writes it into the
    /// tuning set's sweep so that its streams never meet the evaluation's.
    #[serde(default)]
    pub replicate_offset: Option<u64>,
    pub plant: PlantSweep,
    pub limits: LimitsSweep,
    pub graph: GraphSweep,
    pub uncertainty: UncertaintySweep,
    /// Design fractions shared by every variant (part of the scenario of a run).
    #[serde(default)]
    pub design: DesignSweep,
    /// Absolute gains shared by every variant of the paper's law, the alternative to
    /// `[design]` fractions (one form per parameter).
    #[serde(default)]
    pub gains: GainsSweep,
    pub initial: InitialSweep,
    /// Implementation effects beyond the paper, shared by every variant (off by default).
    #[serde(default)]
    pub effects: Option<EffectsSweep>,
    pub variants: Vec<VariantSpec>,
    /// Run until a precision is reached: `every`, `max_runs` and targets such as
    /// `violation_rate = { upper = 3e-5 }` (checked by [`super::stopping::parse`]).
    #[serde(default)]
    pub stopping: Option<std::collections::BTreeMap<String, V>>,
    /// The tuning protocol of `consensus-mc tune` (ignored by `run`): see
    /// [`crate::studies::tune`] and `docs/comparison.md`.
    #[serde(default)]
    pub tuning: Option<TuningSpec>,
    /// How the list-valued keys make grid points: `"product"` (default: every combination)
    /// or `"zip"` (the lists, all of one length L, are read side by side: grid point g takes
    /// the g-th value of every list, L grid points). `consensus-mc sensitivity` writes its
    /// design as a zipped sweep.
    #[serde(default)]
    pub grid: GridMode,
    /// The variance-based sensitivity study of `consensus-mc sensitivity` (ignored by
    /// `run`): see [`crate::studies::sensitivity`] and `docs/sensitivity.md`.
    #[serde(default)]
    pub sensitivity: Option<SensitivitySpec>,
}

/// `grid`: how list-valued keys outside `[[variants]]` combine into grid points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GridMode {
    /// Every combination of the lists' values (the first list varying slowest).
    #[default]
    Product,
    /// The lists side by side: grid point g takes the g-th value of every list.
    Zip,
}

/// `[sensitivity]`: the factors, their ranges and the Saltelli design of
/// `consensus-mc sensitivity` (`docs/sensitivity.md`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensitivitySpec {
    /// N, the base samples: the design has N (d + 2) points for d factors. At least 2.
    pub samples: usize,
    /// Seed of the Sobol' sequence's scrambling and of the bootstrap (default: the sweep's
    /// `seed`).
    #[serde(default)]
    pub seed: Option<u64>,
    /// Bootstrap resamples of the N base rows for the 95 % intervals (default 1000).
    #[serde(default)]
    pub bootstrap: Option<usize>,
    /// The factors: a sweep key path (`"design.k"`, `"graph.p"`, `"graph.n"`, ...) and its
    /// range, `{ uniform = [lo, hi] }`.
    pub factors: toml::Table,
}

/// `[tuning]`: how `consensus-mc tune` chooses every law's gains before evaluating them.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuningSpec {
    /// Runs of the tuning set per arm (each candidate runs on all of them).
    pub runs: usize,
    /// First replicate of the tuning set: tuning replicate `r` draws from streams
    /// `64 (replicate_offset + r) + c`; must be at least the sweep's `runs` so that the tuning
    /// streams never meet the evaluation's. Default 2^20.
    #[serde(default)]
    pub replicate_offset: Option<u64>,
    /// Statistics compared in order, each `"max NAME"` or `"min NAME"`, e.g.
    /// `["max consensus_rate", "min rmst"]`.
    pub objective: Vec<String>,
    /// Candidates of a law that claims the velocity bound (the paper's tanh, filtered and rho
    /// references) are admissible only without a velocity violation on the tuning set.
    /// Default true.
    #[serde(default)]
    pub velocity_bound: Option<bool>,
    /// How candidates are found: `"grid"` (the lists of each `[[variants]]` entry; the
    /// default) or `"cmaes"` (a seeded CMA-ES over the `{ tune = [lo, hi] }` ranges of each
    /// entry, `docs/comparison.md`, *The search*).
    #[serde(default)]
    pub method: Option<String>,
    /// `cmaes`: evaluations per law (the same budget for every law), a multiple of
    /// `population`. Default 48.
    #[serde(default)]
    pub evaluations: Option<usize>,
    /// `cmaes`: samples per generation (at least 4). Default 8.
    #[serde(default)]
    pub population: Option<usize>,
    /// `cmaes`: the tunings of every law, each with its own search and its own evaluation:
    /// `"free"` (no constraint) and `"bound"` (every law, the baselines included, ranked first
    /// by its velocity violations on the tuning set). Default both.
    #[serde(default)]
    pub constraints: Option<Vec<String>>,
    /// The arms: each replaces `[limits]` keys and `[uncertainty]` for its tuning and its
    /// evaluation; every arm shares the seed, so the graphs and initial states.
    pub arms: Vec<ArmSpec>,
}

/// One `[[tuning.arms]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// Letters, digits, `_`, `-`.
    pub name: String,
    /// What the arm is (printed in the report).
    #[serde(default)]
    pub description: Option<String>,
    /// Keys of `[limits]` this arm replaces (e.g. the nominal arm's known `b_min = b_max = 1`,
    /// `tau_max = 0`).
    #[serde(default)]
    pub limits: Option<toml::Table>,
    /// The arm's `[uncertainty]` (both `b` and `tau`), replacing the sweep's.
    #[serde(default)]
    pub uncertainty: Option<toml::Table>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TolSpec {
    /// `eps` of `consensus_time` (default 1e-2): a fixed value or a list (a grid axis, after
    /// every other axis); not drawn.
    pub consensus: Option<V>,
    /// `delta` of `sliding_time` (default `max(2 h a_max, layer width)`).
    pub sliding: Option<f64>,
}

/// `[plant]`. Unknown keys are not refused by serde here: a registered plant
/// (`docs/extending.md`) takes its parameters as further keys of the table, and the sweep's
/// validation (`sweep::plant_kind`) reads the raw table and refuses any key the plant does
/// not have.
#[derive(Debug, Deserialize)]
pub struct PlantSweep {
    /// `double_integrator`, `manipulator` or a registered plant's name.
    pub kind: String,
    /// Manipulators: damping `phi_i` per agent (drawn per agent when a distribution).
    pub phi: Option<V>,
    /// Manipulators: gravity coefficient `g_i` per agent.
    pub g: Option<V>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSweep {
    pub v_min: V,
    pub v_max: V,
    pub u_max: V,
    pub b_min: V,
    pub b_max: V,
    pub tau_max: V,
    pub phi_max: Option<V>,
    pub g_max: Option<V>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphSweep {
    /// strongly_connected, spanning_tree, no_spanning_tree, erdos_renyi, directed_ring,
    /// bidirectional_ring, directed_path, in_star, out_star, complete, paper7.
    pub family: V,
    /// Number of agents (an integer).
    pub n: V,
    /// Probability of each admissible extra edge (erdos_renyi: of every edge).
    pub p: Option<V>,
    /// Number of extra edges (instead of `p`).
    pub extra: Option<V>,
    /// spanning_tree: size of the root component (default 1).
    pub root_size: Option<V>,
    /// no_spanning_tree: number of source components (default 2).
    pub sources: Option<V>,
    /// `constant` (weight `w`, default 1) or `uniform` (`w_lo`, `w_hi`).
    pub weights: Option<V>,
    pub w: Option<V>,
    pub w_lo: Option<V>,
    pub w_hi: Option<V>,
    /// Rescale the weights so that the largest in-degree equals this.
    pub max_in_degree: Option<V>,
    /// circulant: agent i hears (i + o) mod n for each offset o, e.g. `[-1, 3]` (the peers' graph).
    pub offsets: Option<Vec<i64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySweep {
    pub b: RealisationSweep,
    pub tau: RealisationSweep,
}

/// How `b_i(t)` or `tau_i(t)` is drawn for each agent, inside the declared bounds.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealisationSweep {
    /// constant, sines, switching or adversarial (a `choice` is drawn per agent).
    pub kind: V,
    /// constant: position in the bounds, `[0, 1]` for `b` (`b_min + level (b_max - b_min)`),
    /// `[-1, 1]` for `tau` (`level tau_max`). Default: uniform over that range, per agent.
    pub level: Option<V>,
    /// sines: amplitude as a fraction of the half-range (`b`) or of `tau_max`, in `[0, 1]`.
    /// Default 1.
    pub amplitude: Option<V>,
    /// sines: frequency, rad/s. Default 1. The phase is uniform in `[0, 2 pi)` per agent.
    pub frequency: Option<V>,
    /// switching: number of switch times, uniform in `(0, horizon)`. Default 3.
    pub switches: Option<V>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSweep {
    pub alpha: Option<V>,
    pub m: Option<V>,
    pub z: Option<V>,
    pub k: Option<V>,
    pub gamma: Option<V>,
}

/// Absolute values of the paper's gains (eqs. (u), (sigma), (r)), each a *value* (fixed, grid
/// axis or distribution). A distribution is drawn once per run (every agent gets the same
/// value) unless its table says `per = "agent"` (every agent draws its own), e.g.
/// `k = { uniform = [0.2, 0.6], per = "agent" }`; `m` is common to all agents.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainsSweep {
    /// `alpha_i`, in `(tau_max / b_min, u_max)` inside the theorems' conditions.
    pub alpha: Option<V>,
    /// `m` of the reference velocity, `< (v_max - v_min) / 2` inside the conditions.
    pub m: Option<V>,
    /// `z_i`, `<= (v_max - v_min) / 2 - m` inside the conditions.
    pub z: Option<V>,
    /// `k_i`, below agent i's bound inside the conditions.
    pub k: Option<V>,
    /// `gamma_i`, `> 1` inside the conditions.
    pub gamma: Option<V>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSweep {
    /// Positions uniform in `[-x_spread, x_spread]`.
    pub x_spread: V,
    /// `uniform` (in the bounds) or `at_bounds` (each agent at `v_min` or `v_max`).
    pub velocity: V,
}

macro_rules! effects_sweep {
    ($(
        $(#[$doc:meta])*
        $kind:ident $name:ident { column: $column:literal, },
    )*) => {
        /// `[effects]`: implementation effects of every run (`docs/effects.md`), each level a *value*
        /// (fixed, grid axis or distribution, drawn once per run). A key left out is off. The
        /// per-agent effects of the list [`crate::for_each_effect`] are keys between
        /// `quantisation_ratio` and `world`.
        #[derive(Debug, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct EffectsSweep {
            /// Communication delay, whole samples in `[0, MAX_DELAY]` (a continuous distribution is
            /// rounded to the nearest whole sample when drawn).
            pub delay: Option<V>,
            /// `constant` (default: every edge the drawn delay) or `uniform` (each edge its own,
            /// uniform in `0..=delay`).
            pub delay_per_edge: Option<V>,
            /// Probability that a message is lost, per edge and sample, in `[0, 1]` (with
            /// `loss_model = "gilbert_elliott"`: the channel's long-run loss rate).
            pub p_loss: Option<V>,
            /// `iid` (default: each message lost independently with `p_loss`) or `gilbert_elliott`
            /// (a two-state channel per edge, lossless when good and losing every message when bad,
            /// with long-run loss rate `p_loss` and mean bad spell `loss_burst` samples).
            pub loss_model: Option<V>,
            /// The mean length of a Gilbert–Elliott bad spell, samples, >= 1 (`loss_model =
            /// "gilbert_elliott"` only).
            pub loss_burst: Option<V>,
            /// `gaussian` (levels are standard deviations) or `uniform` (half-widths); default
            /// `gaussian`.
            pub noise: Option<V>,
            /// Noise on the agent's own position, velocity and on received positions, >= 0.
            pub noise_position: Option<V>,
            pub noise_velocity: Option<V>,
            pub noise_received: Option<V>,
            /// `sample` (default: each level is a sample's standard deviation or half-width) or
            /// `density` (levels per square root of a second, each sample's `level / sqrt(h)`).
            pub noise_scale: Option<V>,
            /// `uniform` (with `quantisation_step`, >= 0, 0 = off) or `logarithmic` (with
            /// `quantisation_ratio`).
            pub quantisation: Option<V>,
            pub quantisation_step: Option<V>,
            pub quantisation_ratio: Option<V>,
            $(
                $(#[$doc])*
                pub $name: Option<V>,
            )*
            /// `held` (default) or `continuous`: what the plant sees of `b` and `tau` between two
            /// samples (a list is a grid axis: the same runs in both worlds).
            pub world: Option<V>,
        }
    };
}

crate::for_each_effect!(effects_sweep);

/// One `[[variants]]` entry as written. Any numeric key of `law`, `switching`, `design` and
/// `gains` may be a list: the entry then expands into one variant per value (the product of
/// its lists), labelled from `label` (see [`super::expand`]).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantSpec {
    /// The variant's label, or with lists a template such as `"bl_{phi}"`.
    pub label: String,
    /// A baseline law with its gains, e.g. `{ kind = "saturated_pd", k_p = 1.0, k_d = 2.0 }`
    /// (a [`LawSpec`](crate::scenario::LawSpec)); default: the paper's law.
    #[serde(default)]
    pub law: Option<V>,
    /// The paper's law: tanh, filtered, rho, or linear (the ablation).
    #[serde(default)]
    pub reference: Option<ReferenceKind>,
    /// A [`SwitchingSpec`](crate::scenario::SwitchingSpec), e.g.
    /// `{ kind = "boundary_layer", phi = 0.01 }`; default `sign`.
    #[serde(default)]
    pub switching: Option<V>,
    /// Overrides of the shared design fractions for this variant (fixed or distributions;
    /// drawn from a stream of the variant's own, so other variants are unaffected).
    #[serde(default)]
    pub design: DesignSweep,
    /// Overrides with absolute gains (see [`GainsSweep`]), drawn from the variant's stream.
    #[serde(default)]
    pub gains: GainsSweep,
}

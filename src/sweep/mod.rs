//! Sweep files (`sweeps/*.toml`): a raw [`spec::SweepSpec`] read with serde, validated into a
//! [`Sweep`] the engine uses, and [`sample`] which turns a run index into concrete scenarios.
//!
//! Seeding (common random numbers): run `i` is grid point `i / runs`, replicate `i % runs`.
//! Every random draw of a run comes from a ChaCha8 stream keyed by `(seed, replicate,
//! component)` with separate components for limits, plant, graph, uncertainty, design and
//! initial state, so every variant sees the same scenario, every grid point sees the same
//! draws, and adding a variant or a metric changes nothing else.

mod effects;
pub mod expand;
mod feasible;
pub mod param;
pub mod sample;
pub mod spec;
pub mod stopping;

use std::path::{Path, PathBuf};

pub use expand::{Gain, GainForms, GainsDraw};
use param::{GridAxis, Num, Parser, Text};
use spec::{DesignSweep, GraphSweep, RealisationSweep, SweepSpec, V};

use crate::error::InputError;
use crate::scenario::{LawSpec, ReferenceKind, SwitchingSpec};

/// A problem at one key of a sweep file.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    /// Dotted key path, e.g. `graph.p` or `variants[2].label`.
    pub key: String,
    /// 1-based line where the TOML parser or the value's span gives one.
    pub line: Option<usize>,
    pub reason: String,
}

impl SpecError {
    fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            line: None,
            reason: reason.into(),
        }
    }
    pub fn in_file(self, path: &Path) -> InputError {
        InputError::Spec {
            path: path.to_path_buf(),
            key: self.key,
            line: self.line,
            reason: self.reason,
        }
    }
}

/// The realisation kinds a sweep can draw.
pub const REALISATION_KINDS: [&str; 4] = ["constant", "sines", "switching", "adversarial"];
/// The graph families a sweep can draw.
pub(crate) const FAMILIES: [&str; 12] = [
    "strongly_connected",
    "spanning_tree",
    "no_spanning_tree",
    "erdos_renyi",
    "directed_ring",
    "bidirectional_ring",
    "directed_path",
    "in_star",
    "out_star",
    "complete",
    "paper7",
    "circulant",
];

#[derive(Debug, Clone, PartialEq)]
pub struct LimitsDraw {
    pub v_min: Num,
    pub v_max: Num,
    pub u_max: Num,
    pub b_min: Num,
    pub b_max: Num,
    pub tau_max: Num,
    pub phi_max: Option<Num>,
    pub g_max: Option<Num>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct GraphDraw {
    pub family: Text,
    pub n: Num,
    pub p: Option<Num>,
    pub extra: Option<Num>,
    pub root_size: Num,
    pub sources: Num,
    pub weights: Text,
    pub w: Num,
    pub w_lo: Num,
    pub w_hi: Num,
    pub max_in_degree: Option<Num>,
    pub offsets: Vec<i64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RealisationDraw {
    pub kind: Text,
    pub level: Num,
    pub amplitude: Num,
    pub frequency: Num,
    pub switches: Num,
}

/// `[effects]` compiled: each level a value drawn once per run (`None` = off).
#[derive(Debug, Clone, PartialEq)]
pub struct EffectsDraw {
    pub delay: Option<Num>,
    pub delay_per_edge: Text,
    pub p_loss: Option<Num>,
    /// `iid` or `gilbert_elliott`, with its mean bad spell in samples.
    pub loss_model: Text,
    pub loss_burst: Option<Num>,
    pub noise: Text,
    /// `sample` or `density`.
    pub noise_scale: Text,
    /// Own position, own velocity, received position.
    pub noise_levels: [Option<Num>; 3],
    /// `(kind, level)`: `uniform` with its step or `logarithmic` with its ratio.
    pub quantisation: Option<(Text, Num)>,
    /// The levels of the per-agent effects of the list [`crate::for_each_effect`].
    pub agent: effects::AgentLevels,
    /// `held` or `continuous`.
    pub world: Text,
}

/// Design fractions (see [`crate::design::Fractions`]); `None` in a variant = the shared value.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignDraw {
    pub alpha: Option<Num>,
    pub m: Option<Num>,
    pub z: Option<Num>,
    pub k: Option<Num>,
    pub gamma: Option<Num>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    pub label: String,
    /// The label as written in the sweep file (the template of an entry with lists, see
    /// [`expand`]); keys the variant's own random stream, so the variants expanded from one
    /// entry draw the same values.
    pub base: String,
    pub law: LawSpec,
    /// `Some` exactly for the paper's law.
    pub reference: Option<ReferenceKind>,
    pub switching: SwitchingSpec,
    pub design: DesignDraw,
    /// The variant's own absolute gains (`variants[i].gains`).
    pub gains: GainsDraw,
    /// Which parameters the variant takes as absolute values, after its overrides.
    pub absolute: GainForms,
    /// The values of the entry's lists at this variant (key relative to the entry, e.g.
    /// `law.k_p`), in axis order; empty for an entry without lists.
    pub point: Vec<(String, f64)>,
}

/// A checked sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    pub path: PathBuf,
    /// The sweep file's text (embedded in every output file).
    pub text: String,
    pub name: String,
    pub seed: u64,
    pub runs: usize,
    pub step: f64,
    pub horizon: f64,
    /// `tolerances.consensus`: fixed or a grid axis (never drawn).
    pub consensus_tol: Option<Num>,
    pub sliding_tol: Option<f64>,
    pub spectrum_limit: usize,
    pub lyapunov: bool,
    /// Rows per record batch (see [`spec::SweepSpec::batch_rows`]).
    pub batch_rows: usize,
    pub math: crate::fastmath::MathMode,
    pub manipulator: bool,
    /// A registered plant with its parameters (`docs/extending.md`), fixed for the sweep.
    pub plant_ext: Option<crate::spec::ExternalPlant>,
    pub phi: Option<Num>,
    pub g: Option<Num>,
    pub limits: LimitsDraw,
    pub graph: GraphDraw,
    pub b: RealisationDraw,
    pub tau: RealisationDraw,
    pub design: DesignDraw,
    /// Absolute gains shared by every variant of the paper's law (`[gains]`).
    pub gains: GainsDraw,
    pub x_spread: Num,
    pub velocity: Text,
    /// `[effects]`; `None` = the paper's ideal loop (and no effect columns in the rows).
    pub effects: Option<EffectsDraw>,
    pub variants: Vec<Variant>,
    pub axes: Vec<GridAxis>,
    /// `[stopping]`: run until every variant meets its targets (`runs` is then `max_runs`).
    pub stopping: Option<stopping::Stopping>,
    /// Added to every replicate number (0 for a sweep file; `consensus-mc tune` sets it for
    /// the tuning set so that its streams never meet the evaluation's).
    pub replicate_offset: u64,
    /// Extra `(key, value)` pairs for the results file's metadata (the tuning record).
    pub metadata: Vec<(String, String)>,
    /// The raw `[tuning]` section, if any (used by `consensus-mc tune` only).
    pub tuning: Option<spec::TuningSpec>,
    /// The raw `[sensitivity]` section, if any (used by `consensus-mc sensitivity` only).
    pub sensitivity: Option<spec::SensitivitySpec>,
    /// `grid = "zip"`: the lists are read side by side (grid point g takes the g-th value of
    /// each), instead of their product.
    pub zip: bool,
}

impl Sweep {
    /// Runs per record batch: `batch_rows` (default 1,024) rows, in whole runs.
    pub fn runs_per_batch(&self) -> usize {
        (self.batch_rows / self.variants.len()).max(1)
    }

    /// Reads and validates a sweep file.
    pub fn load(path: &Path) -> Result<Sweep, InputError> {
        let bytes = std::fs::read(path).map_err(|source| InputError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let bytes = e.as_bytes();
            let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
            let column = at
                - bytes[..at]
                    .iter()
                    .rposition(|&b| b == b'\n')
                    .map_or(0, |p| p + 1)
                + 1;
            InputError::Parse {
                path: path.to_path_buf(),
                line,
                column,
                message: format!(
                    "not UTF-8 text: byte {at} (0x{:02x}) starts no UTF-8 character",
                    bytes[at]
                ),
            }
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates sweep text; `path` is used in messages and recorded.
    pub fn parse(text: &str, path: &Path) -> Result<Sweep, InputError> {
        let de = toml::Deserializer::parse(text).map_err(|e| toml_error(e, text, path))?;
        let spec: SweepSpec = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let inner = e.into_inner();
            let line = inner.span().map(|s| line_of(text, s.start));
            InputError::Spec {
                path: path.to_path_buf(),
                key,
                line,
                reason: inner.message().to_string(),
            }
        })?;
        Self::from_spec(&spec, text)
            .map(|mut s| {
                s.path = path.to_path_buf();
                s
            })
            .map_err(|e| e.in_file(path))
    }

    /// Number of grid points (product of the grid axes' lengths, or their common length with
    /// `grid = "zip"`; 1 without axes).
    pub fn grid_points(&self) -> usize {
        if self.zip {
            return self.axes.first().map_or(1, |a| a.len());
        }
        self.axes.iter().map(|a| a.len()).product()
    }

    /// The index of the variant labelled `label`, or a message that lists the labels.
    pub(crate) fn variant_index(&self, label: &str) -> Result<usize, String> {
        self.variants
            .iter()
            .position(|v| v.label == label)
            .ok_or_else(|| {
                let all: Vec<_> = self.variants.iter().map(|v| v.label.as_str()).collect();
                format!(
                    "no variant `{label}` in {}; the variants are {}",
                    self.path.display(),
                    all.join(", ")
                )
            })
    }

    /// The concrete scenario of run `run`, variant `variant` (the first when `None`): what
    /// `consensus-mc scenario` prints, for `simulate`.
    pub fn scenario_of(
        &self,
        run: usize,
        variant: Option<&str>,
    ) -> Result<crate::scenario::Scenario, String> {
        if run >= self.total_runs() {
            return Err(format!(
                "--run {run} is outside 0..{} of {}",
                self.total_runs(),
                self.path.display()
            ));
        }
        let v = variant.map_or(Ok(0), |l| self.variant_index(l))?;
        let drawn =
            sample::draw(self, run).map_err(|m| format!("run {run} cannot be drawn: {m}"))?;
        Ok(sample::variant_scenario(self, &drawn, v).0)
    }

    /// Total number of runs, `runs * grid_points`.
    pub fn total_runs(&self) -> usize {
        self.runs * self.grid_points()
    }

    /// Grid coordinates of grid point `g` (the first axis varies slowest).
    pub fn coords(&self, g: usize) -> Vec<usize> {
        if self.zip {
            return vec![g; self.axes.len()];
        }
        let mut c = vec![0; self.axes.len()];
        let mut rest = g;
        for (a, axis) in self.axes.iter().enumerate().rev() {
            c[a] = rest % axis.len();
            rest /= axis.len();
        }
        c
    }

    /// Validates the raw spec.
    pub fn from_spec(s: &SweepSpec, text: &str) -> Result<Sweep, SpecError> {
        let mut p = Parser::new(text);
        let runs = check_top(s)?;
        let (manipulator, plant_ext) = plant_kind(s, text)?;
        // The keys are read in the file's order of sections: it fixes the order of the grid
        // axes (`p.axes`), and so the run indices.
        let (limits, phi, g) = limits_of(&mut p, s, manipulator)?;
        let graph = graph_of(&mut p, &s.graph)?;
        // Uncertainty.
        let b = realisation(&mut p, "uncertainty.b", &s.uncertainty.b, (0.0, 1.0))?;
        let tau = realisation(&mut p, "uncertainty.tau", &s.uncertainty.tau, (-1.0, 1.0))?;
        let (design, gains, variants) = design_and_variants(&mut p, s, &limits, manipulator)?;
        // Initial state.
        let x_spread = p.num("initial.x_spread", &s.initial.x_spread)?;
        if bounds(&x_spread, &p.axes).0 < 0.0 {
            return Err(p.err("initial.x_spread", &s.initial.x_spread, "must be >= 0"));
        }
        let velocity = p.text(
            "initial.velocity",
            &s.initial.velocity,
            &["uniform", "at_bounds"],
        )?;

        let effects = match &s.effects {
            Some(e) => Some(effects::compile(&mut p, e)?),
            None => None,
        };
        // A delay as long as the horizon: no message would ever arrive.
        if let Some(d) = effects.as_ref().and_then(|e| e.delay.as_ref()) {
            let steps = crate::spec::whole_steps(s.step, s.horizon).unwrap_or(usize::MAX);
            let longest = bounds(d, &p.axes).1.round();
            if longest >= steps as f64 {
                return Err(SpecError::new(
                    "effects.delay",
                    format!(
                        "{longest} samples is at least the horizon's {steps} steps: no message would arrive before the run ends"
                    ),
                ));
            }
        }

        let consensus_tol = consensus_tolerance(&mut p, s.tolerances.consensus.as_ref())?;
        let mut sweep = Sweep {
            path: PathBuf::new(),
            text: text.to_string(),
            name: s.name.clone(),
            seed: s.seed,
            runs,
            step: s.step,
            horizon: s.horizon,
            consensus_tol,
            sliding_tol: s.tolerances.sliding,
            spectrum_limit: s
                .spectrum_limit
                .unwrap_or(crate::graph::spectra::DEFAULT_SPECTRUM_LIMIT),
            lyapunov: s.lyapunov.unwrap_or(true),
            batch_rows: s.batch_rows.unwrap_or(1024),
            math: s.math,
            manipulator,
            plant_ext,
            phi,
            g,
            limits,
            graph,
            b,
            tau,
            design,
            gains,
            x_spread,
            velocity,
            effects,
            variants,
            axes: p.axes,
            stopping: None,
            replicate_offset: s.replicate_offset.unwrap_or(0),
            metadata: Vec::new(),
            tuning: s.tuning.clone(),
            sensitivity: s.sensitivity.clone(),
            zip: s.grid == spec::GridMode::Zip,
        };
        check_zip(&sweep)?;
        if let Some(table) = &s.stopping {
            let st = stopping::parse(&Parser::new(text), table, sweep.grid_points())?;
            sweep.runs = st.max_runs;
            sweep.stopping = Some(st);
        }
        check_run_count(&sweep)?;
        feasible::check(s, &sweep, text)?;
        Ok(sweep)
    }
}

/// The top-level keys: name, batch rows, runs, step, horizon, tolerances. Returns the runs
/// per grid point (1 for a sweep with `[stopping]`, replaced by its cap later).
fn check_top(s: &SweepSpec) -> Result<usize, SpecError> {
    if s.name.is_empty()
        || !s
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(SpecError::new(
            "name",
            format!(
                "`{}` must be non-empty letters, digits, `_` or `-` (it names the output file)",
                s.name
            ),
        ));
    }
    if s.batch_rows == Some(0) {
        return Err(SpecError::new("batch_rows", "must be >= 1"));
    }
    let runs = match (s.runs, &s.stopping) {
        (Some(0), _) => return Err(SpecError::new("runs", "must be >= 1")),
        (Some(_), Some(_)) => {
            return Err(SpecError::new(
                "runs",
                "a sweep with [stopping] is capped by stopping.max_runs: leave runs out",
            ));
        }
        (Some(r), None) => r,
        // Replaced by `max_runs` once the grid is known.
        (None, Some(_)) => 1,
        (None, None) => return Err(SpecError::new("runs", "missing: the runs per grid point")),
    };
    if !(s.step.is_finite() && s.step > 0.0) {
        return Err(SpecError::new(
            "step",
            format!("must be finite and > 0, got {}", s.step),
        ));
    }
    for (key, x) in [("step", s.step), ("horizon", s.horizon)] {
        if x.abs() > param::MAX_MAGNITUDE || x != 0.0 && x.abs() < f64::MIN_POSITIVE {
            return Err(SpecError::new(
                key,
                format!(
                    "{x:e} is outside the physical range of a time in seconds ({:e} at most, not subnormal)",
                    param::MAX_MAGNITUDE
                ),
            ));
        }
    }
    if crate::spec::whole_steps(s.step, s.horizon).is_none() {
        return Err(SpecError::new(
            "horizon",
            format!(
                "must be a positive multiple of step = {}, got {}",
                s.step, s.horizon
            ),
        ));
    }
    if let Some(t) = s.tolerances.sliding
        && !(t.is_finite() && t > 0.0)
    {
        return Err(SpecError::new(
            "tolerances.sliding",
            format!("must be finite and > 0, got {t}"),
        ));
    }

    Ok(runs)
}

/// Whether the plant is the manipulator, and the registered plant with its parameters if it
/// is one (read from the raw `[plant]` table of `text`, whose keys beyond `kind` are its
/// parameters; a built-in plant's table may hold only `kind`, `phi` and `g`).
fn plant_kind(
    s: &SweepSpec,
    text: &str,
) -> Result<(bool, Option<crate::spec::ExternalPlant>), SpecError> {
    use crate::scenario::PlantSpec;
    let mut table = toml::from_str::<toml::Table>(text)
        .ok()
        .and_then(|t| t.get("plant").and_then(|p| p.as_table()).cloned())
        .unwrap_or_default();
    let kind = s.plant.kind.as_str();
    if PlantSpec::BUILT_IN.contains(&kind) {
        if let Some(k) = table
            .keys()
            .find(|k| !["kind", "phi", "g"].contains(&k.as_str()))
        {
            return Err(SpecError::new(
                format!("plant.{k}"),
                format!(
                    "unknown key: the plant {kind} takes kind, and phi and g for the manipulator"
                ),
            ));
        }
        return Ok((kind == "manipulator", None));
    }
    table.remove("kind");
    match crate::spec::ExternalPlant::parse(kind, table) {
        Ok(Some(e)) => {
            if let Err((name, msg)) = e.def().check(e.values()) {
                return Err(SpecError::new(format!("plant.{name}"), msg));
            }
            Ok((false, Some(e)))
        }
        Ok(None) => Err(SpecError::new(
            "plant.kind",
            crate::spec::unknown("plant", kind, &PlantSpec::names()),
        )),
        Err(msg) => Err(SpecError::new("plant", msg)),
    }
}

/// An optional numeric key.
fn opt(p: &mut Parser, key: &str, v: &Option<V>) -> Result<Option<Num>, SpecError> {
    v.as_ref().map(|v| p.num(key, v)).transpose()
}

/// `[limits]` and the manipulator's `phi`, `g`, checked over every value they can take
/// (Assumption 1, or 3 for the manipulator, for every combination a run can draw).
#[allow(clippy::type_complexity)]
fn limits_of(
    p: &mut Parser,
    s: &SweepSpec,
    manipulator: bool,
) -> Result<(LimitsDraw, Option<Num>, Option<Num>), SpecError> {
    let l = &s.limits;
    let limits = LimitsDraw {
        v_min: p.num("limits.v_min", &l.v_min)?,
        v_max: p.num("limits.v_max", &l.v_max)?,
        u_max: p.num("limits.u_max", &l.u_max)?,
        b_min: p.num("limits.b_min", &l.b_min)?,
        b_max: p.num("limits.b_max", &l.b_max)?,
        tau_max: p.num("limits.tau_max", &l.tau_max)?,
        phi_max: opt(p, "limits.phi_max", &l.phi_max)?,
        g_max: opt(p, "limits.g_max", &l.g_max)?,
    };
    let (phi, g) = (
        opt(p, "plant.phi", &s.plant.phi)?,
        opt(p, "plant.g", &s.plant.g)?,
    );
    let range = |n: &Num, axes: &[GridAxis]| bounds(n, axes);
    {
        let axes = &p.axes;
        let (vmin_hi, vmax_lo) = (range(&limits.v_min, axes).1, range(&limits.v_max, axes).0);
        if vmin_hi >= vmax_lo {
            return Err(p.err(
                "limits.v_min",
                &l.v_min,
                format!("v_min can reach {vmin_hi}, not below v_max (as low as {vmax_lo})"),
            ));
        }
        for (key, n, v) in [
            ("limits.u_max", &limits.u_max, &l.u_max),
            ("limits.b_min", &limits.b_min, &l.b_min),
        ] {
            if range(n, axes).0 <= 0.0 {
                return Err(p.err(key, v, "must be > 0 for every run"));
            }
        }
        if range(&limits.tau_max, axes).0 < 0.0 {
            return Err(p.err("limits.tau_max", &l.tau_max, "must be >= 0 for every run"));
        }
        if range(&limits.b_max, axes).0 < range(&limits.b_min, axes).1 {
            return Err(p.err("limits.b_max", &l.b_max, "must be >= b_min for every run"));
        }
        // Assumption 1 (or 3) for every combination the sweep can draw.
        let (b_lo, u_lo) = (range(&limits.b_min, axes).0, range(&limits.u_max, axes).0);
        let mut tau_hi = range(&limits.tau_max, axes).1;
        if manipulator {
            let (Some(pm), Some(gm)) = (&limits.phi_max, &limits.g_max) else {
                return Err(SpecError::new(
                    "limits",
                    "a manipulator plant needs phi_max and g_max",
                ));
            };
            let vbar = range(&limits.v_min, axes)
                .0
                .abs()
                .max(range(&limits.v_max, axes).1.abs());
            tau_hi += range(gm, axes).1 + range(pm, axes).1 * vbar;
            if phi.is_none() || g.is_none() {
                return Err(SpecError::new(
                    "plant",
                    "a manipulator plant needs phi and g",
                ));
            }
        } else if limits.phi_max.is_some() || limits.g_max.is_some() || phi.is_some() || g.is_some()
        {
            return Err(SpecError::new(
                "plant",
                "phi, g, phi_max and g_max belong to the manipulator plant only",
            ));
        }
        if !(tau_hi < b_lo * u_lo) {
            return Err(p.err(
            "limits.tau_max",
            &l.tau_max,
            format!(
                "Assumption {} can fail: the disturbance bound reaches {tau_hi}, not below b_min u_max = {}",
                if manipulator { 3 } else { 1 },
                b_lo * u_lo
            ),
        ));
        }
    }

    Ok((limits, phi, g))
}

/// `[graph]`, checked.
fn graph_of(p: &mut Parser, gs: &GraphSweep) -> Result<GraphDraw, SpecError> {
    let family = p.text("graph.family", &gs.family, &FAMILIES)?;
    let n = p.num("graph.n", &gs.n)?;
    let graph = GraphDraw {
        family,
        n,
        p: opt(p, "graph.p", &gs.p)?,
        extra: opt(p, "graph.extra", &gs.extra)?,
        root_size: opt(p, "graph.root_size", &gs.root_size)?.unwrap_or(Num::Fixed(1.0)),
        sources: opt(p, "graph.sources", &gs.sources)?.unwrap_or(Num::Fixed(2.0)),
        weights: match &gs.weights {
            Some(v) => p.text("graph.weights", v, &["constant", "uniform"])?,
            None => Text::Fixed("constant".into()),
        },
        w: opt(p, "graph.w", &gs.w)?.unwrap_or(Num::Fixed(1.0)),
        w_lo: opt(p, "graph.w_lo", &gs.w_lo)?.unwrap_or(Num::Fixed(1.0)),
        w_hi: opt(p, "graph.w_hi", &gs.w_hi)?.unwrap_or(Num::Fixed(1.0)),
        max_in_degree: opt(p, "graph.max_in_degree", &gs.max_in_degree)?,
        offsets: gs.offsets.clone().unwrap_or_default(),
    };
    if gs.p.is_some() && gs.extra.is_some() {
        return Err(SpecError::new("graph", "give either p or extra, not both"));
    }
    check_integer(p, "graph.n", &graph.n, &gs.n, 1.0)?;
    if let (Some(e), Some(v)) = (&graph.extra, &gs.extra) {
        check_integer(p, "graph.extra", e, v, 0.0)?;
    }
    if let (Some(v), Some(pp)) = (&gs.p, &graph.p)
        && !pp.within(&p.axes, 0.0, 1.0)
    {
        return Err(p.err("graph.p", v, "a probability must stay in [0, 1]"));
    }
    for (key, num, v) in [
        ("graph.w", &graph.w, &gs.w),
        ("graph.w_lo", &graph.w_lo, &gs.w_lo),
        ("graph.w_hi", &graph.w_hi, &gs.w_hi),
        (
            "graph.max_in_degree",
            graph.max_in_degree.as_ref().unwrap_or(&Num::Fixed(1.0)),
            &gs.max_in_degree,
        ),
    ] {
        if bounds(num, &p.axes).0 <= 0.0 {
            let e = match v {
                Some(v) => p.err(key, v, "weights must be > 0"),
                None => SpecError::new(key, "weights must be > 0"),
            };
            return Err(e);
        }
    }
    if graph.family.values(&p.axes).contains(&"circulant") && graph.offsets.is_empty() {
        return Err(SpecError::new(
            "graph.offsets",
            "circulant needs a non-empty list of offsets",
        ));
    }
    if graph.family.values(&p.axes).contains(&"erdos_renyi") && graph.p.is_none() {
        return Err(SpecError::new(
            "graph.p",
            "erdos_renyi needs the edge probability p",
        ));
    }

    Ok(graph)
}

/// `[design]`, `[gains]` and the variants, with the fractions and absolute gains checked
/// against the limits.
fn design_and_variants(
    p: &mut Parser,
    s: &SweepSpec,
    limits: &LimitsDraw,
    manipulator: bool,
) -> Result<(DesignDraw, GainsDraw, Vec<Variant>), SpecError> {
    let shared = design_of(p, "design", &s.design)?;
    let design = DesignDraw {
        alpha: Some(shared.alpha.unwrap_or(Num::Fixed(0.5))),
        m: Some(shared.m.unwrap_or(Num::Fixed(0.9))),
        z: Some(shared.z.unwrap_or(Num::Fixed(1.0))),
        k: Some(shared.k.unwrap_or(Num::Fixed(0.8))),
        gamma: Some(shared.gamma.unwrap_or(Num::Fixed(1.5))),
    };
    expand::check_one_form(p, "", &s.design, &s.gains)?;
    let gains = expand::gains_of(p, "gains", &s.gains)?;
    if s.variants.is_empty() {
        return Err(SpecError::new(
            "variants",
            "a sweep needs at least one [[variants]] entry",
        ));
    }
    let variants = expand::variants(p, &s.variants, &expand::Shared { gains: &gains })?;
    // Every m fraction a run can see must leave room for z = z_frac (Delta - m) > 0.
    for (key, m) in std::iter::once(("design.m", design.m.as_ref())).chain(
        variants
            .iter()
            .map(|v| ("variants[].design.m", v.design.m.as_ref())),
    ) {
        if let Some(m) = m
            && !m.within(&p.axes, f64::MIN_POSITIVE, 1.0 - 1e-12)
        {
            return Err(SpecError::new(
                key,
                "the m fraction must stay in (0, 1): z_i = z (Delta - m) needs m < Delta",
            ));
        }
    }
    for (key, gm) in std::iter::once(("design.gamma", design.gamma.as_ref())).chain(
        variants
            .iter()
            .map(|v| ("variants[].design.gamma", v.design.gamma.as_ref())),
    ) {
        if let Some(gm) = gm
            && bounds(gm, &p.axes).0 <= 0.0
        {
            return Err(SpecError::new(
                key,
                "gamma must be > 0 (the theorems need > 1)",
            ));
        }
    }

    // Absolute gains the law cannot use, with the key (and line) they came from.
    let spans = |v: &Variant, name: &str| -> (String, Option<usize>) {
        let entry = s.variants.iter().position(|e| e.label == v.base);
        let own = entry.and_then(|i| {
            let g = &s.variants[i].gains;
            let f = match name {
                "alpha" => &g.alpha,
                "m" => &g.m,
                "z" => &g.z,
                "k" => &g.k,
                _ => &g.gamma,
            };
            f.as_ref()
                .map(|x| (format!("variants[{i}].gains.{name}"), x))
        });
        let shared = || {
            let g = &s.gains;
            let f = match name {
                "alpha" => &g.alpha,
                "m" => &g.m,
                "z" => &g.z,
                "k" => &g.k,
                _ => &g.gamma,
            };
            f.as_ref().map(|x| (format!("gains.{name}"), x))
        };
        match own.or_else(shared) {
            Some((k, x)) => (k, Some(p.line_of(x.span().start))),
            None => (format!("gains.{name}"), None),
        }
    };
    expand::check_gains(p, &variants, &gains, &spans, limits, manipulator)?;

    Ok((design, gains, variants))
}

/// `tolerances.consensus`: a fixed value or a list (a grid axis, read after every other key,
/// so that it is the last axis), each value finite and > 0. A distribution is refused: no
/// random stream is set aside for it.
fn consensus_tolerance(p: &mut Parser<'_>, v: Option<&spec::V>) -> Result<Option<Num>, SpecError> {
    let Some(v) = v else {
        return Ok(None);
    };
    let key = "tolerances.consensus";
    let n = p.num(key, v)?;
    if !matches!(n, Num::Fixed(_) | Num::Grid(_)) {
        return Err(p.err(
            key,
            v,
            "takes a fixed value or a list (a grid axis), not a distribution: no random stream is set aside for it",
        ));
    }
    let lo = bounds(&n, &p.axes).0;
    if lo <= 0.0 {
        return Err(p.err(key, v, format!("must be finite and > 0, got {lo}")));
    }
    Ok(Some(n))
}

/// `grid = "zip"` reads the lists side by side, so they must have one length.
fn check_zip(sweep: &Sweep) -> Result<(), SpecError> {
    let Some(first) = sweep.axes.first().filter(|_| sweep.zip) else {
        return Ok(());
    };
    match sweep.axes.iter().find(|a| a.len() != first.len()) {
        Some(a) => Err(SpecError::new(
            a.key(),
            format!(
                "grid = \"zip\" reads the lists side by side, so every list must have the length of `{}` ({}), not {}",
                first.key(),
                first.len(),
                a.len()
            ),
        )),
        None => Ok(()),
    }
}

/// `runs x grid points` and `replicate_offset + runs` must not wrap around (2^62 x 4 would
/// be 0).
fn check_run_count(sweep: &Sweep) -> Result<(), SpecError> {
    let grid = if sweep.zip {
        Some(sweep.grid_points())
    } else {
        sweep
            .axes
            .iter()
            .try_fold(1usize, |acc, a| acc.checked_mul(a.len()))
    };
    // Too many runs is said of `runs` (a large offset is said of `replicate_offset` below).
    match grid.and_then(|g| sweep.runs.checked_mul(g)) {
        Some(total) if total <= u32::MAX as usize => {}
        _ => {
            return Err(SpecError::new(
                "runs",
                format!(
                    "runs = {} x {} grid points is more than 2^32 - 1 runs",
                    sweep.runs,
                    grid.map_or("too many".to_string(), |g| g.to_string())
                ),
            ));
        }
    }
    if sweep.replicate_offset.saturating_add(sweep.runs as u64) > u32::MAX as u64 {
        return Err(SpecError::new(
            "replicate_offset",
            format!(
                "replicate_offset + runs = {} + {} must stay below 2^32",
                sweep.replicate_offset, sweep.runs
            ),
        ));
    }
    Ok(())
}

/// The smallest and largest value a parameter can take.
pub fn bounds(n: &Num, axes: &[GridAxis]) -> (f64, f64) {
    let fold = |xs: &mut dyn Iterator<Item = f64>| {
        xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
    };
    match n {
        Num::Fixed(x) => (*x, *x),
        Num::Grid(a) => match &axes[*a] {
            GridAxis::Num { values, .. } => fold(&mut values.iter().copied()),
            GridAxis::Text { .. } => (f64::NAN, f64::NAN),
        },
        Num::Uniform(a, b) | Num::LogUniform(a, b) => (*a, *b),
        Num::Normal { lo, hi, .. } => (*lo, *hi),
        Num::Choice(xs) => fold(&mut xs.iter().copied()),
    }
}

fn check_integer(p: &Parser, key: &str, n: &Num, v: &V, min: f64) -> Result<(), SpecError> {
    let ok = match n {
        Num::Fixed(x) => x.fract() == 0.0 && *x >= min,
        Num::Grid(a) => match &p.axes[*a] {
            GridAxis::Num { values, .. } => values.iter().all(|x| x.fract() == 0.0 && *x >= min),
            GridAxis::Text { .. } => false,
        },
        Num::Choice(xs) => xs.iter().all(|x| x.fract() == 0.0 && *x >= min),
        // Continuous distributions are rounded to the nearest integer when drawn.
        Num::Uniform(a, _) | Num::LogUniform(a, _) => *a >= min,
        Num::Normal { lo, .. } => *lo >= min,
    };
    if ok {
        Ok(())
    } else {
        Err(p.err(key, v, format!("must be an integer >= {min}")))
    }
}

fn realisation(
    p: &mut Parser,
    key: &str,
    r: &RealisationSweep,
    level_range: (f64, f64),
) -> Result<RealisationDraw, SpecError> {
    let kind = p.text(&format!("{key}.kind"), &r.kind, &REALISATION_KINDS)?;
    let mut num = |name: &str,
                   v: &Option<V>,
                   default: Num,
                   lo: f64,
                   hi: f64|
     -> Result<Num, SpecError> {
        let k = format!("{key}.{name}");
        match v {
            None => Ok(default),
            Some(v) => {
                let n = p.num(&k, v)?;
                if !n.within(&p.axes, lo, hi) {
                    return Err(p.err(&k, v, format!("must stay in [{lo}, {hi}] so that the realisation stays inside the declared bounds")));
                }
                Ok(n)
            }
        }
    };
    let level = num(
        "level",
        &r.level,
        Num::Uniform(level_range.0, level_range.1),
        level_range.0,
        level_range.1,
    )?;
    let amplitude = num("amplitude", &r.amplitude, Num::Fixed(1.0), 0.0, 1.0)?;
    let frequency = num("frequency", &r.frequency, Num::Fixed(1.0), 0.0, f64::MAX)?;
    let switches = num("switches", &r.switches, Num::Fixed(3.0), 0.0, 1e6)?;
    Ok(RealisationDraw {
        kind,
        level,
        amplitude,
        frequency,
        switches,
    })
}

fn design_is_empty(d: &DesignDraw) -> bool {
    d.alpha.is_none() && d.m.is_none() && d.z.is_none() && d.k.is_none() && d.gamma.is_none()
}

fn design_of(p: &mut Parser, key: &str, d: &DesignSweep) -> Result<DesignDraw, SpecError> {
    let mut num = |name: &str, v: &Option<V>| {
        v.as_ref()
            .map(|v| p.num(&format!("{key}.{name}"), v))
            .transpose()
    };
    Ok(DesignDraw {
        alpha: num("alpha", &d.alpha)?,
        m: num("m", &d.m)?,
        z: num("z", &d.z)?,
        k: num("k", &d.k)?,
        gamma: num("gamma", &d.gamma)?,
    })
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
        + 1
}

fn toml_error(e: toml::de::Error, text: &str, path: &Path) -> InputError {
    let line = e.span().map(|s| line_of(text, s.start));
    InputError::Spec {
        path: path.to_path_buf(),
        key: String::new(),
        line,
        reason: e.message().to_string(),
    }
}

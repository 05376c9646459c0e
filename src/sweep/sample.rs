//! A run index → the concrete [`Scenario`] of each variant, with the drawn facts a
//! Monte-Carlo row records. Pure: the same sweep and index give the same scenario.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::param::{Num, Point};
use super::{DesignDraw, Gain, GainsDraw, RealisationDraw, Sweep};
use crate::controller::reference;
use crate::design::{self, Fractions};
use crate::graph::Digraph;
use crate::graph::families::{self, Extra, Weights};
use crate::scenario::{
    ControllerSpec, GraphSpec, InitialState, LawSpec, Limits, OneOrEach, ParamSpec, PerAgent,
    PlantSpec, Realisation, ReferenceKind, Scenario, SineTerm, SwitchingSpec, Tolerances,
    UncertaintySpec,
};

/// Components of a run's randomness, each its own ChaCha8 stream.
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub enum Stream {
    Limits = 0,
    Plant = 1,
    Graph = 2,
    Uncertainty = 3,
    Design = 4,
    Initial = 5,
    /// Shared absolute gains (`[gains]`).
    Gains = 6,
    /// The levels of `[effects]` drawn per run.
    Effects = 7,
    /// The run's in-loop effect streams (losses, noise; drawn delays at word 0), the
    /// scenario's `effects.stream` ([`crate::spec::EffectsSpec`]).
    EffectLoop = 8,
}

/// The first stream number of a replicate's components, `64 * replicate` (the `stream_base`
/// column).
pub fn stream_base(replicate: usize) -> u64 {
    (replicate as u64) * 64
}

/// The generator of one component of one replicate: ChaCha8 seeded with the master seed,
/// stream `replicate * 64 + component` (variants' own draws use `32 + variant hash % 32`, see
/// [`variant_stream`]).
///
/// A run can be re-drawn outside the engine from its row's `seed` and `stream_base`:
///
/// ```
/// use rand::{RngExt, SeedableRng};
/// use rand_chacha::ChaCha8Rng;
/// use consensus_mc::sweep::sample::{Stream, stream, stream_base};
/// let (seed, replicate) = (2026u64, 17usize);
/// let mut mine = ChaCha8Rng::seed_from_u64(seed);
/// mine.set_stream(stream_base(replicate) + Stream::Initial as u64);
/// let mut engine = stream(seed, replicate, Stream::Initial as u64);
/// assert_eq!(mine.random::<u64>(), engine.random::<u64>());
/// ```
pub fn stream(seed: u64, replicate: usize, component: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream_base(replicate) + component);
    rng
}

/// The generator of a variant's own draws (its design and gains overrides) in one replicate:
/// ChaCha8 seeded with `seed ^ h`, stream `64 * replicate + 32 + h % 32`, `h` the FNV-1a hash
/// of the variant's label as written in the sweep file (the same for every variant expanded
/// from one entry).
pub fn variant_stream(seed: u64, replicate: usize, base_label: &str) -> ChaCha8Rng {
    let h = label_hash(base_label);
    stream(seed ^ h, replicate, 32 + h % 32)
}

/// FNV-1a of a label: the variant's own stream does not depend on the variant's position.
fn label_hash(label: &str) -> u64 {
    label.bytes().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

/// What was drawn for one run (shared by every variant).
#[derive(Debug, Clone)]
pub struct Drawn {
    pub run: usize,
    pub grid_point: usize,
    pub replicate: usize,
    pub family: String,
    pub graph: Digraph,
    pub b_kind: String,
    pub tau_kind: String,
    /// Agents per realisation kind (in [`super::REALISATION_KINDS`] order) of `b` and `tau`.
    pub b_counts: [u64; 4],
    pub tau_counts: [u64; 4],
    /// The drawn edge probability or extra-edge count of the graph family (`None` if the
    /// family took neither).
    pub graph_p: Option<f64>,
    pub graph_extra: Option<u64>,
    /// `D(0) = max x_i(0) - min x_i(0)`.
    pub initial_disagreement: f64,
    /// Shared design fractions of this run.
    pub fractions: Fractions,
    /// Shared absolute gains of this run, per agent (`[gains]`).
    pub gains: design::Fixed,
    /// The scenario with the shared fractions (variants replace the controller).
    pub base: Scenario,
}

fn int(x: f64) -> usize {
    x.round().max(0.0) as usize
}

fn kind_counts(kinds: &[String]) -> [u64; 4] {
    let mut c = [0u64; 4];
    for k in kinds {
        if let Some(i) = super::REALISATION_KINDS.iter().position(|r| r == k) {
            c[i] += 1;
        }
    }
    c
}

/// Absolute gains for `n` agents: a per-run value repeated, or one draw per agent.
fn draw_gains(g: &GainsDraw, n: usize, point: &Point<'_>, rng: &mut ChaCha8Rng) -> design::Fixed {
    let mut each = |x: &Option<Gain>| {
        x.as_ref().map(|x| {
            if x.per_agent {
                (0..n).map(|_| x.num.draw(point, rng)).collect()
            } else {
                vec![x.num.draw(point, rng); n]
            }
        })
    };
    let alpha = each(&g.alpha);
    let m = each(&g.m).map(|v| v.first().copied().unwrap_or(f64::NAN));
    let z = each(&g.z);
    let k = each(&g.k);
    let gamma = each(&g.gamma);
    design::Fixed {
        alpha,
        m,
        z,
        k,
        gamma,
    }
}

fn kind_summary(kinds: &[String]) -> String {
    if kinds.iter().all(|k| *k == kinds[0]) {
        kinds[0].clone()
    } else {
        "mixed".into()
    }
}

fn fractions(
    d: &DesignDraw,
    point: &Point<'_>,
    rng: &mut ChaCha8Rng,
    base: &Fractions,
) -> Fractions {
    let mut draw =
        |n: &Option<Num>, dflt: f64| n.as_ref().map(|n| n.draw(point, rng)).unwrap_or(dflt);
    Fractions {
        alpha: draw(&d.alpha, base.alpha),
        m: draw(&d.m, base.m),
        z: draw(&d.z, base.z),
        k: draw(&d.k, base.k),
        gamma: draw(&d.gamma, base.gamma),
    }
}

fn realisations(
    r: &RealisationDraw,
    n: usize,
    is_b: bool,
    horizon: f64,
    point: &Point<'_>,
    rng: &mut ChaCha8Rng,
) -> (Vec<Realisation>, Vec<String>) {
    // Realisations are written as fractions of the bounds here; `scale` maps them into the
    // declared bounds after the limits are known (so the uncertainty stream does not depend
    // on the limit values).
    let mut out = Vec::with_capacity(n);
    let mut kinds = Vec::with_capacity(n);
    for _ in 0..n {
        let kind = r.kind.draw(point, rng);
        let real = match kind.as_str() {
            "constant" => Realisation::Constant {
                value: r.level.draw(point, rng),
            },
            "sines" => {
                let amplitude = r.amplitude.draw(point, rng);
                let frequency = r.frequency.draw(point, rng);
                let phase = rng.random_range(0.0..std::f64::consts::TAU);
                Realisation::Sines {
                    offset: 0.0,
                    terms: vec![SineTerm {
                        amplitude,
                        frequency,
                        phase,
                    }],
                }
            }
            "switching" => {
                let k = int(r.switches.draw(point, rng));
                let mut times: Vec<f64> = (0..k).map(|_| rng.random_range(0.0..horizon)).collect();
                times.sort_by(f64::total_cmp);
                times.dedup();
                let lo = if is_b { 0.0 } else { -1.0 };
                let levels = (0..=times.len())
                    .map(|_| rng.random_range(lo..=1.0))
                    .collect();
                Realisation::Switching { times, levels }
            }
            _ => Realisation::Adversarial,
        };
        out.push(real);
        kinds.push(kind);
    }
    (out, kinds)
}

/// Maps a realisation drawn in fractions into `[lo, hi]` (`b`: fraction 0..1 → `lo..hi`;
/// `tau`: -1..1 → `-tau_max..tau_max`, with `lo = -hi`), inside the bounds by construction:
/// the range that validation computes (`Signal::range`, in floating point) lies in
/// `[lo, hi]`, where the exact arithmetic could land an ulp outside (`mid ± half` for
/// `b_min = 1, b_max = 1.2`). Levels are clamped; a sine's amplitudes are lowered by an ulp
/// at a time until its range fits (a few ulps at most).
fn scale(r: Realisation, is_b: bool, lo: f64, hi: f64) -> Realisation {
    let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
    let level = |f: f64| {
        let v = if is_b { lo + f * (hi - lo) } else { f * hi };
        v.clamp(lo, hi)
    };
    let fitted = |offset: f64, mut terms: Vec<SineTerm>| {
        // `Signal::range` of the compiled sines: the offset plus or minus the sum of the
        // amplitudes' magnitudes, summed in term order.
        let fits = |terms: &[SineTerm]| {
            let a: f64 = terms.iter().map(|t| t.amplitude.abs()).sum();
            offset - a >= lo && offset + a <= hi
        };
        while !fits(&terms) {
            for t in terms.iter_mut() {
                if t.amplitude > 0.0 {
                    t.amplitude = t.amplitude.next_down();
                } else if t.amplitude < 0.0 {
                    t.amplitude = t.amplitude.next_up();
                }
            }
        }
        Realisation::Sines { offset, terms }
    };
    match r {
        Realisation::Constant { value } => Realisation::Constant {
            value: level(value),
        },
        Realisation::Sines { terms, .. } => fitted(
            if is_b { mid } else { 0.0 },
            terms
                .into_iter()
                .map(|t| SineTerm {
                    amplitude: t.amplitude * if is_b { half } else { hi },
                    ..t
                })
                .collect(),
        ),
        Realisation::Switching { times, levels } => Realisation::Switching {
            times,
            levels: levels.into_iter().map(level).collect(),
        },
        Realisation::Adversarial => Realisation::Adversarial,
    }
}

/// The graph of a run: its family, the graph, and the drawn edge probability or extra count.
type BuiltGraph = (String, Digraph, Option<f64>, Option<u64>);

fn build_graph(s: &Sweep, point: &Point<'_>, rng: &mut ChaCha8Rng) -> Result<BuiltGraph, String> {
    let g = &s.graph;
    let family = g.family.draw(point, rng);
    let n = int(g.n.draw(point, rng));
    let extra = match (&g.p, &g.extra) {
        (Some(p), _) => Extra::Probability(p.draw(point, rng)),
        (None, Some(e)) => Extra::Count(int(e.draw(point, rng))),
        (None, None) => Extra::NONE,
    };
    let mut weights = match g.weights.draw(point, rng).as_str() {
        "uniform" => Weights::Uniform {
            lo: g.w_lo.draw(point, rng),
            hi: g.w_hi.draw(point, rng),
        },
        _ => Weights::Constant(g.w.draw(point, rng)),
    };
    if let Some(t) = &g.max_in_degree {
        weights = Weights::max_in_degree(t.draw(point, rng), weights);
    }
    let (graph_p, graph_extra) = match extra {
        Extra::Probability(p) => (Some(p), None),
        Extra::Count(c) if g.extra.is_some() => (None, Some(c as u64)),
        _ => (None, None),
    };
    let root_size = int(g.root_size.draw(point, rng));
    let sources = int(g.sources.draw(point, rng));
    let built = match family.as_str() {
        "strongly_connected" => families::strongly_connected(n, extra, &weights, rng),
        "spanning_tree" => families::spanning_tree(n, root_size, extra, &weights, rng),
        "no_spanning_tree" => families::no_spanning_tree(n, sources, extra, &weights, rng),
        "erdos_renyi" => {
            let p = match extra {
                Extra::Probability(p) => p,
                _ => 0.0,
            };
            families::erdos_renyi(n, p, &weights, rng)
        }
        shape => {
            let fixed = match shape {
                "directed_ring" => families::directed_ring(n, 1.0),
                "bidirectional_ring" => families::bidirectional_ring(n, 1.0),
                "directed_path" => families::directed_path(n, 1.0),
                "in_star" => families::in_star(n, 1.0),
                "out_star" => families::out_star(n, 1.0),
                "complete" => families::complete(n, 1.0),
                "circulant" => families::circulant(n, &g.offsets, 1.0),
                _ => families::paper7(1.0),
            };
            fixed.and_then(|g| families::reweighted(&g, &weights, rng))
        }
    };
    built
        .map(|g| (family, g, graph_p, graph_extra))
        .map_err(|e| e.to_string())
}

/// Draws run `run` of the sweep. `Err` carries a message for runs whose drawn parameters no
/// graph or scenario can satisfy (recorded as `invalid_scenario` rows).
pub fn draw(s: &Sweep, run: usize) -> Result<Drawn, String> {
    let grid_point = run / s.runs;
    let replicate = (s.replicate_offset as usize) + run % s.runs;
    let coords = s.coords(grid_point);
    let point = Point {
        axes: &s.axes,
        coords: &coords,
    };

    let limits = draw_limits(s, &point, replicate);

    let mut rng = stream(s.seed, replicate, Stream::Graph as u64);
    let (family, graph, graph_p, graph_extra) = build_graph(s, &point, &mut rng)?;
    let n = graph.n();

    let plant = draw_plant(s, n, &point, replicate);

    let mut rng = stream(s.seed, replicate, Stream::Uncertainty as u64);
    let (b, b_kinds) = realisations(&s.b, n, true, s.horizon, &point, &mut rng);
    let (tau, tau_kinds) = realisations(&s.tau, n, false, s.horizon, &point, &mut rng);
    let b = b
        .into_iter()
        .map(|r| scale(r, true, limits.b_min, limits.b_max))
        .collect();
    let tau = tau
        .into_iter()
        .map(|r| scale(r, false, -limits.tau_max, limits.tau_max))
        .collect();

    let mut rng = stream(s.seed, replicate, Stream::Design as u64);
    let fr = fractions(&s.design, &point, &mut rng, &Fractions::default());

    let (x, v) = draw_initial(s, &limits, n, &point, replicate);

    let initial_disagreement = x.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - x.iter().copied().fold(f64::INFINITY, f64::min);

    let mut rng = stream(s.seed, replicate, Stream::Gains as u64);
    let gains = draw_gains(&s.gains, n, &point, &mut rng);

    let base = Scenario {
        name: Some(format!("{} run {run}", s.name)),
        graph: GraphSpec {
            n,
            edges: graph.edges(),
        },
        plant,
        limits,
        uncertainty: UncertaintySpec {
            b: OneOrEach::Each(b),
            tau: OneOrEach::Each(tau),
        },
        // Placeholder: every variant replaces the controller (`variant_scenario`).
        controller: ControllerSpec::paper(
            ReferenceKind::Tanh,
            SwitchingSpec::default(),
            ParamSpec::Design(fr),
        ),
        initial: InitialState { x, v, xhat: None },
        step: s.step,
        horizon: s.horizon,
        tolerances: Tolerances {
            consensus: consensus_tolerance(s, grid_point),
            sliding: s.sliding_tol,
        },
        math: s.math,
        effects: s.effects.as_ref().map(|e| {
            let mut rng = stream(s.seed, replicate, Stream::Effects as u64);
            let loop_stream = stream_base(replicate) + Stream::EffectLoop as u64;
            super::effects::draw(e, &point, &mut rng, s.seed, loop_stream)
        }),
    };
    Ok(Drawn {
        run,
        grid_point,
        replicate,
        family,
        graph,
        b_kind: kind_summary(&b_kinds),
        tau_kind: kind_summary(&tau_kinds),
        b_counts: kind_counts(&b_kinds),
        tau_counts: kind_counts(&tau_kinds),
        graph_p,
        graph_extra,
        initial_disagreement: if n > 0 { initial_disagreement } else { 0.0 },
        fractions: fr,
        gains,
        base,
    })
}

/// The limits of a run (its own stream).
fn draw_limits(s: &Sweep, point: &Point, replicate: usize) -> Limits {
    let mut rng = stream(s.seed, replicate, Stream::Limits as u64);
    let l = &s.limits;
    let mut d = |n: &Num| n.draw(point, &mut rng);
    Limits {
        v_min: d(&l.v_min),
        v_max: d(&l.v_max),
        u_max: d(&l.u_max),
        b_min: d(&l.b_min),
        b_max: d(&l.b_max),
        tau_max: d(&l.tau_max),
        phi_max: l.phi_max.as_ref().map(&mut d),
        g_max: l.g_max.as_ref().map(&mut d),
    }
}

/// The plant of a run of `n` agents (its own stream): a manipulator's `phi_i` and `g_i` drawn
/// per agent.
fn draw_plant(s: &Sweep, n: usize, point: &Point, replicate: usize) -> PlantSpec {
    let mut rng = stream(s.seed, replicate, Stream::Plant as u64);
    if let Some(e) = s.plant_ext {
        PlantSpec::External(e)
    } else if s.manipulator {
        let (phi, g) = (
            s.phi.as_ref().expect("validated"),
            s.g.as_ref().expect("validated"),
        );
        let phi: Vec<f64> = (0..n).map(|_| phi.draw(point, &mut rng)).collect();
        let g: Vec<f64> = (0..n).map(|_| g.draw(point, &mut rng)).collect();
        PlantSpec::Manipulator {
            phi: PerAgent::Each(phi),
            g: PerAgent::Each(g),
        }
    } else {
        PlantSpec::DoubleIntegrator
    }
}

/// The initial positions and velocities of a run of `n` agents (its own stream).
fn draw_initial(
    s: &Sweep,
    limits: &Limits,
    n: usize,
    point: &Point,
    replicate: usize,
) -> (Vec<f64>, Vec<f64>) {
    let mut rng = stream(s.seed, replicate, Stream::Initial as u64);
    let spread = s.x_spread.draw(point, &mut rng);
    let velocity = s.velocity.draw(point, &mut rng);
    let x: Vec<f64> = (0..n)
        .map(|_| {
            if spread > 0.0 {
                rng.random_range(-spread..=spread)
            } else {
                0.0
            }
        })
        .collect();
    let v: Vec<f64> = (0..n)
        .map(|_| match velocity.as_str() {
            "at_bounds" => {
                if rng.random_bool(0.5) {
                    limits.v_max
                } else {
                    limits.v_min
                }
            }
            _ => rng.random_range(limits.v_min..=limits.v_max),
        })
        .collect();
    (x, v)
}

/// `eps` of the runs of grid point `g`: the sweep's fixed value or its grid value (never
/// drawn: nothing is read from a random stream), the default 1e-2 without one.
pub(crate) fn consensus_tolerance(s: &Sweep, g: usize) -> f64 {
    match &s.consensus_tol {
        None => Tolerances::default().consensus,
        Some(Num::Fixed(x)) => *x,
        Some(Num::Grid(a)) => match &s.axes[*a] {
            super::param::GridAxis::Num { values, .. } => values[s.coords(g)[*a]],
            super::param::GridAxis::Text { .. } => Tolerances::default().consensus,
        },
        Some(_) => unreachable!("a drawn tolerance is refused at load"),
    }
}

/// The scenario of variant `v` on a drawn run, and the design fractions it uses (those of
/// parameters given as absolute values, [`super::Variant::absolute`], are not used). Without
/// absolute values the controller's parameters are the fractions (`ParamSpec::Design`);
/// with some, every parameter is written out (`ParamSpec::Explicit`): the absolute ones as
/// drawn, the others placed from their fractions around them ([`design::place_mixed`]).
pub fn variant_scenario(s: &Sweep, drawn: &Drawn, v: usize) -> (Scenario, Fractions) {
    let var = &s.variants[v];
    let coords = s.coords(drawn.grid_point);
    let point = Point {
        axes: &s.axes,
        coords: &coords,
    };
    let mut rng = variant_stream(s.seed, drawn.replicate, &var.base);
    let fr = fractions(&var.design, &point, &mut rng, &drawn.fractions);
    let own = draw_gains(&var.gains, drawn.graph.n(), &point, &mut rng);
    let params = if var.law.is_paper() && var.absolute.any() {
        explicit(s, drawn, var, &fr, own).unwrap_or(ParamSpec::Design(fr))
    } else {
        ParamSpec::Design(fr)
    };
    let mut sc = drawn.base.clone();
    sc.name = Some(format!(
        "{} run {} variant {}",
        s.name, drawn.run, var.label
    ));
    sc.controller = match var.law {
        LawSpec::Paper => ControllerSpec {
            law: LawSpec::Paper,
            reference: var.reference,
            switching: var.switching,
            params: Some(params),
        },
        law => ControllerSpec {
            law,
            reference: None,
            switching: SwitchingSpec::default(),
            params: None,
        },
    };
    (sc, fr)
}

/// The explicit parameters of a variant with absolute gains; `None` when the drawn limits are
/// invalid (the scenario's validation then reports them).
fn explicit(
    s: &Sweep,
    drawn: &Drawn,
    var: &super::Variant,
    fr: &Fractions,
    own: design::Fixed,
) -> Option<ParamSpec> {
    let l = &drawn.base.limits;
    let d = match &s.plant_ext {
        Some(e) => {
            let drift = |l: &Limits| e.def().drift(e.values(), l);
            crate::scenario::check_limits_with(l, false, s.step, Some((e.def().name(), &drift)))
                .ok()?
        }
        None => crate::scenario::check_limits(l, s.manipulator, s.step).ok()?,
    };
    let shared = &drawn.gains;
    // Per parameter: the variant's own absolute value, else (unless the variant gives a
    // fraction) the shared one.
    let pick = |own: Option<Vec<f64>>, mine: bool, shared: &Option<Vec<f64>>| {
        if !mine {
            None
        } else {
            own.or_else(|| shared.clone())
        }
    };
    let a = var.absolute;
    let fixed = design::Fixed {
        alpha: pick(own.alpha, a.alpha, &shared.alpha),
        m: if a.m { own.m.or(shared.m) } else { None },
        z: pick(own.z, a.z, &shared.z),
        k: pick(own.k, a.k, &shared.k),
        gamma: pick(own.gamma, a.gamma, &shared.gamma),
    };
    let p = design::place_mixed(
        fr,
        &fixed,
        drawn.graph.in_degrees(),
        d.delta,
        l.u_max,
        l.b_min,
        d.tau_eff,
        !reference::facts(var.reference.unwrap_or(ReferenceKind::Tanh)).graph_free,
    );
    Some(ParamSpec::Explicit {
        m: p.m,
        alpha: PerAgent::Each(p.alpha),
        z: PerAgent::Each(p.z),
        k: PerAgent::Each(p.k),
        gamma: PerAgent::Each(p.gamma),
    })
}

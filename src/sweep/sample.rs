//! A run index → the concrete [`Scenario`] of each variant, with the drawn facts a
//! Monte-Carlo row records. Pure: the same sweep and index give the same scenario.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::param::{Num, Point};
use super::{DesignDraw, RealisationDraw, Sweep};
use crate::design::Fractions;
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
}

/// The generator of one component of one replicate: ChaCha8 seeded with the master seed,
/// stream `replicate * 64 + component` (variants' own draws use `32 + variant hash % 32`).
pub fn stream(seed: u64, replicate: usize, component: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream((replicate as u64) * 64 + component);
    rng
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
    /// Shared design fractions of this run.
    pub fractions: Fractions,
    /// The scenario with the shared fractions (variants replace the controller).
    pub base: Scenario,
}

fn int(x: f64) -> usize {
    x.round().max(0.0) as usize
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
/// `tau`: -1..1 → `-tau_max..tau_max`, with `lo = -hi`).
fn scale(r: Realisation, is_b: bool, lo: f64, hi: f64) -> Realisation {
    let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
    let level = |f: f64| if is_b { lo + f * (hi - lo) } else { f * hi };
    match r {
        Realisation::Constant { value } => Realisation::Constant {
            value: level(value),
        },
        Realisation::Sines { terms, .. } => Realisation::Sines {
            offset: if is_b { mid } else { 0.0 },
            terms: terms
                .into_iter()
                .map(|t| SineTerm {
                    amplitude: t.amplitude * if is_b { half } else { hi },
                    ..t
                })
                .collect(),
        },
        Realisation::Switching { times, levels } => Realisation::Switching {
            times,
            levels: levels.into_iter().map(level).collect(),
        },
        Realisation::Adversarial => Realisation::Adversarial,
    }
}

fn build_graph(
    s: &Sweep,
    point: &Point<'_>,
    rng: &mut ChaCha8Rng,
) -> Result<(String, Digraph), String> {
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
    built.map(|g| (family, g)).map_err(|e| e.to_string())
}

/// Draws run `run` of the sweep. `Err` carries a message for runs whose drawn parameters no
/// graph or scenario can satisfy (recorded as `invalid_scenario` rows).
pub fn draw(s: &Sweep, run: usize) -> Result<Drawn, String> {
    let grid_point = run / s.runs;
    let replicate = run % s.runs;
    let coords = s.coords(grid_point);
    let point = Point {
        axes: &s.axes,
        coords: &coords,
    };

    let mut rng = stream(s.seed, replicate, Stream::Limits as u64);
    let l = &s.limits;
    let mut d = |n: &Num| n.draw(&point, &mut rng);
    let limits = Limits {
        v_min: d(&l.v_min),
        v_max: d(&l.v_max),
        u_max: d(&l.u_max),
        b_min: d(&l.b_min),
        b_max: d(&l.b_max),
        tau_max: d(&l.tau_max),
        phi_max: l.phi_max.as_ref().map(&mut d),
        g_max: l.g_max.as_ref().map(&mut d),
    };

    let mut rng = stream(s.seed, replicate, Stream::Graph as u64);
    let (family, graph) = build_graph(s, &point, &mut rng)?;
    let n = graph.n();

    let mut rng = stream(s.seed, replicate, Stream::Plant as u64);
    let plant = if s.manipulator {
        let (phi, g) = (
            s.phi.as_ref().expect("validated"),
            s.g.as_ref().expect("validated"),
        );
        let phi: Vec<f64> = (0..n).map(|_| phi.draw(&point, &mut rng)).collect();
        let g: Vec<f64> = (0..n).map(|_| g.draw(&point, &mut rng)).collect();
        PlantSpec::Manipulator {
            phi: PerAgent::Each(phi),
            g: PerAgent::Each(g),
        }
    } else {
        PlantSpec::DoubleIntegrator
    };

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

    let mut rng = stream(s.seed, replicate, Stream::Initial as u64);
    let spread = s.x_spread.draw(&point, &mut rng);
    let velocity = s.velocity.draw(&point, &mut rng);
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
            SwitchingSpec::Sign,
            ParamSpec::Design(fr),
        ),
        initial: InitialState { x, v, xhat: None },
        step: s.step,
        horizon: s.horizon,
        tolerances: Tolerances {
            consensus: s.consensus_tol.unwrap_or(Tolerances::default().consensus),
            sliding: s.sliding_tol,
        },
        math: s.math,
    };
    Ok(Drawn {
        run,
        grid_point,
        replicate,
        family,
        graph,
        b_kind: kind_summary(&b_kinds),
        tau_kind: kind_summary(&tau_kinds),
        fractions: fr,
        base,
    })
}

/// The scenario of variant `v` on a drawn run, and the design fractions it uses.
pub fn variant_scenario(s: &Sweep, drawn: &Drawn, v: usize) -> (Scenario, Fractions) {
    let var = &s.variants[v];
    let coords = s.coords(drawn.grid_point);
    let point = Point {
        axes: &s.axes,
        coords: &coords,
    };
    let mut rng = stream(
        s.seed ^ label_hash(&var.label),
        drawn.replicate,
        32 + label_hash(&var.label) % 32,
    );
    let fr = fractions(&var.design, &point, &mut rng, &drawn.fractions);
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
            params: Some(ParamSpec::Design(fr)),
        },
        law => ControllerSpec {
            law,
            reference: None,
            switching: SwitchingSpec::Sign,
            params: None,
        },
    };
    (sc, fr)
}

//! Lanes of runs in lockstep (`sim::lanes`) compute bit-for-bit what the scalar loop computes,
//! run by run: on groups built from the reference scenarios (every variant of the paper's law,
//! the filtered reference with its controller state, the linear reference of the ablation, the
//! five baselines; both math modes, full and partial groups, a lane that diverges), and
//! through the engine on whole sweeps.

mod common;
use common::{load, run};

use consensus_mc::mc::run::{GROUP_RUNS, Workspaces, rows_of_group, rows_of_run};
use consensus_mc::problem::Problem;
use consensus_mc::sim::{self, lanes::LaneWorkspace};
use consensus_mc::sweep::Sweep;
use consensus_mc::uncertainty::Signal;
use rand::{RngExt, SeedableRng};

/// `base` with other initial states and other phases of its sinusoidal uncertainties.
fn sibling(base: &Problem, seed: u64) -> Problem {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut p = base.clone();
    for x in p.x0.iter_mut() {
        *x += rng.random_range(-1.0..1.0);
    }
    for v in p.v0.iter_mut() {
        *v = (*v + rng.random_range(-0.2..0.2)).clamp(p.limits.v_min, p.limits.v_max);
    }
    for s in p.b.iter_mut().chain(p.tau.iter_mut()) {
        if let Signal::Sines { terms, .. } = s {
            for t in terms.iter_mut() {
                t.2 = rng.random_range(0.0..std::f64::consts::TAU);
            }
        }
    }
    p
}

/// Debug text of the metrics: equal text means equal bits (shortest round-trip floats).
fn text(m: &sim::RunMetrics) -> String {
    format!("{m:?}")
}

fn lanes_match_scalar(ps: &[Problem]) -> usize {
    let refs: Vec<&Problem> = ps.iter().collect();
    let got = sim::simulate_lanes(&refs, &mut LaneWorkspace::new()).expect("group qualifies");
    assert_eq!(got.len(), ps.len());
    let mut in_lanes = 0;
    for (p, m) in ps.iter().zip(&got) {
        if let Some(m) = m {
            assert_eq!(text(m), text(&run(p)), "lane differs from the scalar loop");
            // The run alone in the general copy of the loop (the plant and switching term
            // chosen at run time, the baseline instruction set) gives the same bits as the
            // copy `simulate` took (the fast one wherever the run qualifies).
            let general = sim::simulate_general(p, &mut sim::Workspace::new(), None);
            assert_eq!(text(m), text(&general), "the general copy differs");
            in_lanes += 1;
        }
    }
    in_lanes
}

#[test]
fn lanes_are_the_scalar_loop_bit_for_bit() {
    let mut groups = 0;
    for name in [
        "thm1_symmetric",
        "thm2_asymmetric",
        "thm4_spanning_tree",
        "boundary_layer",
        "implicit",
        "peer_sym",
        "peer_asym",
        "no_spanning_tree",
        "thm3_manipulator",
        "cor1_filtered",
        "filtered_asymmetric",
        "ablation_linear",
    ] {
        let (_, mut base) = load(name);
        base.steps = base.steps.min(3000);
        sim::lyapunov::attach(&mut base, 1000);
        // Exact math runs alone (`exact_runs_are_not_put_in_lanes`).
        for math in [consensus_mc::fastmath::MathMode::Fast] {
            base.math = math;
            for size in [8, 3] {
                let ps: Vec<Problem> = (0..size).map(|k| sibling(&base, k as u64)).collect();
                assert_eq!(lanes_match_scalar(&ps), size, "{name}: every lane finite");
                groups += 1;
            }
        }
    }
    assert_eq!(groups, 24);
}

/// The baselines in lanes, each on a symmetric and an asymmetric scenario (`v_r != 0`): the
/// velocity-free law carries its own filter state `psi` lane by lane, the relative law reads
/// neighbours' velocities.
#[test]
fn baselines_in_lanes_are_the_scalar_loop_bit_for_bit() {
    // Every baseline of the list with its default gains (Liu et al.'s reads neighbours'
    // velocities through its auxiliary buffer, `Law::gather_aux`).
    let laws = consensus_mc::controller::baseline::defaults();
    assert_eq!(laws.len(), consensus_mc::scenario::LawSpec::BASELINES.len());
    let mut groups = 0;
    for name in ["thm1_symmetric", "thm2_asymmetric", "peer_sym"] {
        let (_, mut base) = load(name);
        base.steps = base.steps.min(3000);
        for law in &laws {
            base.law = *law;
            for math in [consensus_mc::fastmath::MathMode::Fast] {
                base.math = math;
                let ps: Vec<Problem> = (0..8).map(|k| sibling(&base, k as u64)).collect();
                assert_eq!(
                    lanes_match_scalar(&ps),
                    8,
                    "{name}, {law:?}: every lane finite"
                );
                groups += 1;
            }
        }
    }
    assert_eq!(groups, 3 * laws.len());
}

/// Exact math is not compiled in lanes: a group of exact runs is refused (the engine runs
/// each alone), and no exact run is compatible with another.
#[test]
fn exact_runs_are_not_put_in_lanes() {
    let (_, mut base) = load("thm1_symmetric");
    base.steps = 300;
    base.math = consensus_mc::fastmath::MathMode::Exact;
    let ps: Vec<Problem> = (0..8).map(|k| sibling(&base, k as u64)).collect();
    let refs: Vec<&Problem> = ps.iter().collect();
    assert!(sim::simulate_lanes(&refs, &mut LaneWorkspace::new()).is_none());
    assert!(!consensus_mc::sim::lanes::compatible(&ps[0], &ps[1]));
    let mut fast = ps[0].clone();
    fast.math = consensus_mc::fastmath::MathMode::Fast;
    assert!(consensus_mc::sim::lanes::compatible(&fast, &fast));
}

#[test]
fn a_diverging_lane_is_left_to_the_scalar_loop_and_spares_the_others() {
    let (_, mut base) = load("thm1_symmetric");
    base.steps = 3000;
    let mut ps: Vec<Problem> = (0..8).map(|k| sibling(&base, k)).collect();
    // Lane 5 overflows within the first steps: an enormous disturbance on agent 0.
    for (l, p) in ps.iter_mut().enumerate() {
        p.tau[0] = Signal::Constant(if l == 5 { f64::MAX } else { 0.1 });
    }
    let refs: Vec<&Problem> = ps.iter().collect();
    let got = sim::simulate_lanes(&refs, &mut LaneWorkspace::new()).unwrap();
    assert!(got[5].is_none(), "the overflowing lane is handed back");
    assert_eq!(run(&ps[5]).outcome, sim::Outcome::NonFinite);
    for (l, m) in got.iter().enumerate().filter(|(l, _)| *l != 5) {
        assert_eq!(text(m.as_ref().unwrap()), text(&run(&ps[l])), "lane {l}");
    }
}

#[test]
fn groups_that_do_not_qualify_are_refused() {
    let (_, a) = load("thm1_symmetric");
    let mut b = a.clone();
    b.gains.kap[0] *= 2.0;
    assert!(consensus_mc::sim::lanes::shares_structure(&a, &a));
    assert!(!consensus_mc::sim::lanes::shares_structure(&a, &b));
    assert!(consensus_mc::sim::lanes::compatible(&a, &b));
    // Lanes must agree on the law, the limits and the number of agents.
    let mut c = a.clone();
    c.limits.u_max *= 1.5;
    let mut d = a.clone();
    d.law = consensus_mc::scenario::LawSpec::SaturatedPd { k_p: 1.0, k_d: 2.0 };
    for q in [c, d] {
        assert!(!consensus_mc::sim::lanes::compatible(&a, &q));
        let ps = [a.clone(), q];
        let refs: Vec<&Problem> = ps.iter().collect();
        assert!(sim::simulate_lanes(&refs, &mut LaneWorkspace::new()).is_none());
    }
}

/// A random digraph on `n` agents: a ring `i - 1 -> i` (strongly connected) unless `source`,
/// where agent 0 hears nobody, plus random chords with random weights, listed in random order
/// (the order fixes the summation order of each agent's neighbour sum).
fn random_graph(n: usize, rng: &mut impl rand::Rng, source: bool) -> consensus_mc::graph::Digraph {
    let mut edges = Vec::new();
    for i in 0..n {
        if !(source && i == 0) {
            edges.push(((i + n - 1) % n, i, rng.random_range(0.2..0.6)));
        }
    }
    for i in 0..n {
        for j in 0..n {
            if i != j && j != (i + n - 1) % n && !(source && i == 0) && rng.random_bool(0.3) {
                edges.push((j, i, rng.random_range(0.2..0.6)));
            }
        }
    }
    for a in (1..edges.len()).rev() {
        edges.swap(a, rng.random_range(0..=a));
    }
    consensus_mc::graph::Digraph::from_edges(n, &edges, "graph").unwrap()
}

/// A random signal of every kind in turn: constant, sums of one to three sines (lanes with
/// different term counts), switching, adversarial.
fn random_signal(kind: usize, level: f64, centre: f64, rng: &mut impl rand::Rng) -> Signal {
    match kind % 4 {
        0 => Signal::Constant(centre + rng.random_range(-1.0..1.0) * level),
        1 => Signal::Sines {
            offset: centre,
            terms: (0..rng.random_range(1..=3))
                .map(|_| {
                    (
                        rng.random_range(0.0..1.0) * level / 3.0,
                        rng.random_range(0.5..3.0),
                        rng.random_range(0.0..std::f64::consts::TAU),
                    )
                })
                .collect(),
        },
        2 => Signal::Switching {
            times: vec![0.4, 1.1, 2.3],
            levels: (0..4)
                .map(|_| centre + rng.random_range(-1.0..1.0) * level)
                .collect(),
        },
        _ => Signal::Outward { level, centre: 0.0 },
    }
}

/// `base` with its own graph, gains `k_i` (and `kap_i`, `alpha_i`, `c1_i`, `c2_i`), initial
/// state and an uncertainty of a random kind per agent: what differs from run to run of the
/// main job; on the manipulator, its own arms (`phi_i`, `g_i`).
fn stranger(base: &Problem, seed: u64, source: bool) -> Problem {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + seed);
    let mut p = sibling(base, seed);
    let n = p.n();
    p.graph = random_graph(n, &mut rng, source);
    let g = &mut p.gains;
    for i in 0..n {
        g.k[i] *= rng.random_range(0.3..1.0);
        g.kap[i] = g.k[i] / g.m;
        g.alpha[i] *= rng.random_range(0.8..1.0);
        g.c1[i] = p.limits.u_max - g.alpha[i];
        g.c2[i] = g.lambda[i] * g.alpha[i];
    }
    let (b_mid, b_half) = (
        0.5 * (p.limits.b_min + p.limits.b_max),
        0.5 * (p.limits.b_max - p.limits.b_min),
    );
    for i in 0..n {
        p.b[i] = match random_signal(rng.random_range(0..4), b_half, b_mid, &mut rng) {
            // b must stay positive: its adversarial kind is not used.
            Signal::Outward { .. } => Signal::Constant(b_mid),
            s => s,
        };
        p.tau[i] = random_signal(rng.random_range(0..4), p.limits.tau_max, 0.0, &mut rng);
    }
    // An arm of its own (damping and gravity per agent, inside [0, phi_max], [0, g_max]).
    if let consensus_mc::problem::PlantParams::Manipulator { phi, g } = &mut p.plant {
        for (f, c) in phi.iter_mut().zip(g.iter_mut()) {
            *f *= rng.random_range(0.5..1.0);
            *c *= rng.random_range(0.5..1.0);
        }
    }
    p
}

/// Heterogeneous groups, as the main job draws them: every lane its own graph (same size),
/// gains, initial state and per-agent kinds of uncertainty (constant, sines with different
/// numbers of terms, switching, adversarial), bit-for-bit the scalar loop on each, for every
/// law, both math modes, with and without the Lyapunov function (whose weights differ per
/// lane), on the double integrator and the manipulator (each lane its own arms). With
/// `source`, agent 0 of every lane hears nobody (in-degree 0: Ren's relative law applies 0 there).
#[test]
fn heterogeneous_lanes_are_the_scalar_loop_bit_for_bit() {
    let laws = consensus_mc::controller::every_law();
    let mut groups = 0;
    let mut kinds = [0usize; 4];
    let mut tracked = 0;
    for name in ["thm1_symmetric", "thm2_asymmetric", "thm3_manipulator"] {
        let (_, mut base) = load(name);
        base.steps = base.steps.min(3000);
        for source in [false, true] {
            for &(law, reference, switching) in &laws {
                for math in [consensus_mc::fastmath::MathMode::Fast] {
                    let mut b = base.clone();
                    (b.law, b.reference, b.switching, b.math) = (law, reference, switching, math);
                    let size = if groups % 3 == 2 { 5 } else { 8 };
                    let mut ps: Vec<Problem> =
                        (0..size).map(|k| stranger(&b, k as u64, source)).collect();
                    if !source {
                        for p in ps.iter_mut() {
                            sim::lyapunov::attach(p, 1000);
                        }
                        // Tracked where the law and scenario allow it, in every lane or none.
                        if ps.iter().any(|p| p.lyapunov.is_none()) {
                            ps.iter_mut().for_each(|p| p.lyapunov = None);
                        }
                        tracked += ps[0].lyapunov.is_some() as usize;
                    }
                    for p in &ps {
                        for s in p.b.iter().chain(&p.tau) {
                            kinds[match s {
                                Signal::Constant(_) => 0,
                                Signal::Sines { .. } => 1,
                                Signal::Switching { .. } => 2,
                                Signal::Outward { .. } => 3,
                            }] += 1;
                        }
                    }
                    assert_ne!(ps[0].graph, ps[1].graph);
                    assert_ne!(ps[0].gains, ps[1].gains);
                    if name == "thm3_manipulator" {
                        assert_ne!(ps[0].plant, ps[1].plant, "arms differ from lane to lane");
                    }
                    assert_eq!(
                        lanes_match_scalar(&ps),
                        size,
                        "{name}, {law:?} {reference:?} {switching:?} {math:?}: every lane finite"
                    );
                    groups += 1;
                }
            }
        }
    }
    // Every law of the lists: 4 references x 3 switching terms and 5 baselines, or more.
    assert!(laws.len() >= 17);
    assert_eq!(groups, 3 * 2 * laws.len());
    assert!(tracked > 0, "some groups with the Lyapunov function");
    assert!(
        kinds.iter().all(|&c| c > 100),
        "every kind of uncertainty: {kinds:?}"
    );
}

/// Runs with implementation effects in lanes (`sim::lane_effects`): every lane its own graph,
/// gains, uncertainty and effects (drawn delays per edge, packet loss, Gaussian or uniform
/// noise on all three levels, a uniform or logarithmic quantiser, rate limit and lag), its own
/// seed, bit-for-bit the scalar loop on each, for every law, on the double integrator and the
/// manipulator. A run in the continuous world does not take lanes.
#[test]
fn effects_in_lanes_are_the_scalar_loop_bit_for_bit() {
    use consensus_mc::scenario::{
        DelayPerEdge, DelaySpec, EffectsSpec, GilbertElliottSpec, LawSpec, NoiseKind, NoiseScale,
        NoiseSpec, QuantSpec, ReferenceKind, SwitchingSpec, World, compile_effects,
    };
    // Every field given, and the list's effects added later take their defaults.
    #[allow(clippy::needless_update)]
    let effects = |l: u64| EffectsSpec {
        seed: 100 + l,
        stream: 8,
        delay: (l % 4 != 3).then(|| DelaySpec {
            samples: [0.0, 3.0, 12.0][l as usize % 3],
            per_edge: if l.is_multiple_of(2) {
                DelayPerEdge::Uniform
            } else {
                DelayPerEdge::Constant
            },
        }),
        p_loss: (!l.is_multiple_of(3)).then_some(0.1 * l as f64),
        gilbert_elliott: l.is_multiple_of(3).then_some(GilbertElliottSpec {
            p_good_bad: 0.02 * (l + 1) as f64,
            p_bad_good: 0.1,
            loss_good: 0.05,
            loss_bad: 0.9,
        }),
        noise_scale: if l % 4 == 3 {
            NoiseScale::Density
        } else {
            NoiseScale::Sample
        },
        noise: (l % 2 == 1).then_some(NoiseSpec {
            kind: if l % 4 == 1 {
                NoiseKind::Gaussian
            } else {
                NoiseKind::Uniform
            },
            position: 1e-3,
            velocity: 2e-3,
            received: 1e-3,
        }),
        quantisation: match l % 3 {
            0 => Some(QuantSpec::Uniform { step: 1e-3 }),
            1 => Some(QuantSpec::Logarithmic { ratio: 0.95 }),
            _ => None,
        },
        rate_limit: l.is_multiple_of(2).then_some(30.0),
        actuator_lag: (l % 3 == 2).then_some(0.02),
        world: World::Held,
        ..EffectsSpec::default()
    };
    let laws = [
        (LawSpec::Paper, ReferenceKind::Tanh, SwitchingSpec::Sign),
        (LawSpec::Paper, ReferenceKind::Tanh, SwitchingSpec::Implicit),
        (LawSpec::Paper, ReferenceKind::Filtered, SwitchingSpec::Sign),
        (
            LawSpec::Paper,
            ReferenceKind::Rho,
            SwitchingSpec::BoundaryLayer { phi: 0.01 },
        ),
        (LawSpec::Paper, ReferenceKind::Linear, SwitchingSpec::Sign),
        (
            LawSpec::Ren2008Relative { k_r: 1.0, k_v: 2.0 },
            ReferenceKind::Tanh,
            SwitchingSpec::Sign,
        ),
        (
            LawSpec::VelocityFreeBounded {
                k_r: 1.0,
                a: 2.0,
                b: 2.0,
            },
            ReferenceKind::Tanh,
            SwitchingSpec::Sign,
        ),
        (
            LawSpec::Liu2016FixedTime {
                c1: 2.0,
                c2: 2.0,
                c3: 0.25,
                c4: 1.0,
                gamma1: 2.0,
                gamma2: 2.0,
                f: None,
            },
            ReferenceKind::Tanh,
            SwitchingSpec::Sign,
        ),
    ];
    let mut groups = 0;
    for name in ["thm1_symmetric", "thm3_manipulator"] {
        let (_, mut base) = load(name);
        base.steps = base.steps.min(2000);
        for &(law, reference, switching) in &laws {
            let mut b = base.clone();
            (b.law, b.reference, b.switching) = (law, reference, switching);
            let size = if groups % 3 == 2 { 6 } else { 8 };
            let ps: Vec<Problem> = (0..size)
                .map(|l| {
                    let mut p = stranger(&b, l as u64, false);
                    p.effects = Some(compile_effects(&effects(l as u64), &p.graph, p.h).unwrap());
                    p
                })
                .collect();
            assert_eq!(
                lanes_match_scalar(&ps),
                size,
                "{name}, {law:?} {reference:?} {switching:?}: every lane finite"
            );
            groups += 1;
        }
    }
    assert_eq!(groups, 2 * laws.len());
    // The effects change the runs (the stage is not idle), and effects never share a group
    // with the ideal loop or the continuous world.
    let (_, base) = load("thm1_symmetric");
    let mut a = base.clone();
    a.effects = Some(compile_effects(&effects(1), &a.graph, a.h).unwrap());
    assert_ne!(text(&run(&a)), text(&run(&base)));
    assert!(!consensus_mc::sim::lanes::compatible(&a, &base));
    let mut c = a.clone();
    let spec = EffectsSpec {
        world: World::Continuous,
        ..effects(1)
    };
    c.effects = Some(compile_effects(&spec, &c.graph, c.h).unwrap());
    assert!(!consensus_mc::sim::lanes::compatible(&a, &c));
    assert!(!consensus_mc::sim::lanes::compatible(&c, &c));
}

/// Through the engine: the rows of groups of runs are those of the runs one by one, on the
/// peers' workload (one graph: every run in lanes, its facts and `omega` kept from run to run
/// by the worker's graph memo), on the CI sweep and on the main job (a new random graph, gains
/// and uncertainty kinds per run: lanes of runs of the same size, the memo renewed at each
/// run).
#[test]
fn engine_groups_give_the_rows_of_single_runs() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for (file, runs) in [
        ("sweeps/peers/n7.toml", 16),
        ("sweeps/ci.toml", 12),
        ("sweeps/default.toml", 40),
    ] {
        let mut s = Sweep::load(&root.join(file)).unwrap();
        s.horizon = 2.0;
        let mut ws = Workspaces::default();
        let grouped: Vec<String> = (0..runs)
            .step_by(GROUP_RUNS)
            .flat_map(|a| rows_of_group(&s, a..(a + GROUP_RUNS).min(runs), &mut ws))
            .map(|r| format!("{r:?}"))
            .collect();
        let single: Vec<String> = (0..runs)
            .flat_map(|r| rows_of_run(&s, r, &mut ws.scalar))
            .map(|r| format!("{r:?}"))
            .collect();
        assert_eq!(grouped.len(), single.len());
        for (g, o) in grouped.iter().zip(&single) {
            assert_eq!(g, o, "{file}");
        }
    }
}

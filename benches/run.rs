//! One run of the closed loop: the peers' scenario (n = 7, 20,000 steps), per plant,
//! reference and switching term. Throughput in agent-steps.

use std::path::Path;

use consensus_mc::problem::Problem;
use consensus_mc::scenario::{self, ReferenceKind, SwitchingSpec};
use consensus_mc::sim::{self, Workspace, lanes::LaneWorkspace};
use consensus_mc::sweep::{Sweep, sample};
use criterion::measurement::WallTime;
use criterion::{
    BenchmarkGroup, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main,
};

fn load(name: &str) -> scenario::Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("sweeps/scenarios")
        .join(format!("{name}.json"));
    scenario::parse(&std::fs::read_to_string(&path).unwrap(), &path).unwrap()
}

fn one_run(c: &mut Criterion) {
    let mut group = c.benchmark_group("one_run_n7_20k_steps");
    let base = load("peer_sym");
    let variants = [
        ("tanh_sign", ReferenceKind::Tanh, SwitchingSpec::Sign),
        (
            "filtered_sign",
            ReferenceKind::Filtered,
            SwitchingSpec::Sign,
        ),
        ("rho_sign", ReferenceKind::Rho, SwitchingSpec::Sign),
        (
            "tanh_boundary_layer",
            ReferenceKind::Tanh,
            SwitchingSpec::BoundaryLayer { phi: 0.01 },
        ),
        (
            "tanh_implicit",
            ReferenceKind::Tanh,
            SwitchingSpec::Implicit,
        ),
        ("linear_sign", ReferenceKind::Linear, SwitchingSpec::Sign),
    ];
    for (label, reference, switching) in variants {
        let mut sc = base.clone();
        sc.controller.reference = Some(reference);
        sc.controller.switching = switching;
        let p = scenario::validate(&sc).unwrap();
        group.throughput(Throughput::Elements((p.n() * p.steps) as u64));
        let mut ws = Workspace::new();
        group.bench_with_input(BenchmarkId::from_parameter(label), &p, |b, p| {
            b.iter(|| sim::simulate(p, &mut ws, None))
        });
    }
    let manip = consensus_mc::studies::reproduce::CASES[0];
    let mut sc = manip.scenario();
    sc.horizon = 20.0;
    let p = scenario::validate(&sc).unwrap();
    group.throughput(Throughput::Elements((p.n() * p.steps) as u64));
    let mut ws = Workspace::new();
    group.bench_with_input(
        BenchmarkId::from_parameter("manipulator_rk4"),
        &p,
        |b, p| b.iter(|| sim::simulate(p, &mut ws, None)),
    );
    group.finish();
}

/// One run of the peers' workload at each size (sweeps/peers: n = 7, 100, 1000; every metric,
/// the Lyapunov function included), drawn from the sweep as the engine does.
fn one_run_per_size(c: &mut Criterion) {
    let mut group = c.benchmark_group("one_run_peers_workload");
    for n in [7, 100, 1000] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("sweeps/peers/n{n}.toml"));
        let s = Sweep::load(&path).unwrap();
        let drawn = sample::draw(&s, 0).unwrap();
        let (sc, _) = sample::variant_scenario(&s, &drawn, 0);
        let mut p = scenario::validate(&sc).unwrap();
        sim::lyapunov::attach(&mut p, s.spectrum_limit);
        group.throughput(Throughput::Elements((p.n() * p.steps) as u64));
        let mut ws = Workspace::new();
        group.bench_with_input(BenchmarkId::from_parameter(n), &p, |b, p| {
            b.iter(|| sim::simulate(p, &mut ws, None))
        });
    }
    group.finish();
}

/// The problems of runs 0..8 (first variant) of the sweep `sweeps/peers/<name>.toml`, each
/// passed through `edit`, with the Lyapunov function tracked where it is defined.
fn eight_peer_problems(name: &str, edit: impl Fn(&mut Problem)) -> Vec<Problem> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("sweeps/peers/{name}.toml"));
    let s = Sweep::load(&path).unwrap();
    (0..8)
        .map(|r| {
            let drawn = sample::draw(&s, r).unwrap();
            let (sc, _) = sample::variant_scenario(&s, &drawn, 0);
            let mut p = scenario::validate(&sc).unwrap();
            edit(&mut p);
            sim::lyapunov::attach(&mut p, s.spectrum_limit);
            p
        })
        .collect()
}

/// `lanes/<id>` (the eight problems stepped in lockstep, `sim::lanes`) against
/// `one_by_one/<id>` (the same eight through the scalar loop).
fn lanes_against_one_by_one(
    group: &mut BenchmarkGroup<'_, WallTime>,
    id: impl std::fmt::Display,
    ps: &[Problem],
) {
    let refs: Vec<_> = ps.iter().collect();
    group.throughput(Throughput::Elements((8 * ps[0].n() * ps[0].steps) as u64));
    let mut lws = LaneWorkspace::new();
    group.bench_function(BenchmarkId::new("lanes", &id), |b| {
        b.iter(|| sim::simulate_lanes(&refs, &mut lws).unwrap())
    });
    let mut ws = Workspace::new();
    group.bench_function(BenchmarkId::new("one_by_one", &id), |b| {
        b.iter(|| {
            ps.iter()
                .map(|p| sim::simulate(p, &mut ws, None))
                .collect::<Vec<_>>()
        })
    });
}

/// Eight runs of the peers' workload stepped in lockstep against the same eight one by one:
/// the gain of the lanes at each size.
fn lanes_per_size(c: &mut Criterion) {
    let mut group = c.benchmark_group("eight_runs_peers_workload");
    for n in [7, 100] {
        lanes_against_one_by_one(
            &mut group,
            n,
            &eight_peer_problems(&format!("n{n}"), |_| {}),
        );
    }
    group.finish();
}

/// Eight runs of the peers' n = 7 workload under each baseline law, in lanes against one by
/// one: the lanes of the laws with neighbour velocities (Ren's relative law) or their own
/// state (the velocity-free law's `psi`), and Liu et al.'s law, which gathers the neighbours'
/// velocities into its auxiliary buffer.
fn lanes_per_law(c: &mut Criterion) {
    use consensus_mc::scenario::LawSpec;
    let mut group = c.benchmark_group("eight_runs_baselines_n7");
    for (name, law) in [
        ("saturated_pd", LawSpec::SaturatedPd { k_p: 1.0, k_d: 2.0 }),
        (
            "ren2008_relative",
            LawSpec::Ren2008Relative { k_r: 1.0, k_v: 2.0 },
        ),
        (
            "velocity_free_bounded",
            LawSpec::VelocityFreeBounded {
                k_r: 1.0,
                a: 2.0,
                b: 2.0,
            },
        ),
        (
            "liu2016_fixed_time",
            LawSpec::Liu2016FixedTime {
                c1: 2.0,
                c2: 2.0,
                c3: 0.25,
                c4: 1.0,
                gamma1: 2.0,
                gamma2: 2.0,
                f: None,
            },
        ),
    ] {
        let ps = eight_peer_problems("n7", |p| p.law = law);
        lanes_against_one_by_one(&mut group, name, &ps);
    }
    group.finish();
}

/// A small sweep end to end on one thread: drawing, graph facts, conditions, simulation of every
/// variant and the Arrow batch (tests/data/tiny.toml, 20 runs x 3 variants).
fn small_sweep(c: &mut Criterion) {
    use consensus_mc::mc::engine;
    use consensus_mc::store::row;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tiny.toml");
    let s = Sweep::load(&path).unwrap();
    let schema = std::sync::Arc::new(row::schema(false));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let spaces = engine::WorkerSpaces::new(1);
    let mut group = c.benchmark_group("small_sweep_end_to_end");
    group.throughput(Throughput::Elements(s.total_runs() as u64));
    group.bench_function("tiny_20_runs_3_variants", |b| {
        b.iter(|| {
            let rows = pool.install(|| engine::rows_of_runs(&s, 0..s.total_runs(), &spaces));
            row::batch(&rows, schema.clone()).unwrap()
        })
    });
    group.finish();
}

/// One run of the peers' scenario alone (width one) with each implementation effect
/// (`docs/effects.md`): its cost against the ideal run alone, and against every effect at
/// level zero (the stage doing nothing but copying).
fn effects(c: &mut Criterion) {
    use consensus_mc::scenario::{
        DelayPerEdge, DelaySpec, EffectsSpec, NoiseKind, NoiseSpec, QuantSpec, World,
    };
    let mut group = c.benchmark_group("effects_n7_20k_steps");
    let base = load("peer_sym");
    let none = EffectsSpec::default();
    let cases: Vec<(&str, Option<EffectsSpec>)> = vec![
        ("ideal", None),
        ("stage_at_zero", Some(none.clone())),
        (
            "delay_10",
            Some(EffectsSpec {
                delay: Some(DelaySpec {
                    samples: 10.0,
                    per_edge: DelayPerEdge::Constant,
                }),
                ..none.clone()
            }),
        ),
        (
            "loss_0.2",
            Some(EffectsSpec {
                p_loss: Some(0.2),
                ..none.clone()
            }),
        ),
        (
            "loss_bursty_0.2",
            Some(EffectsSpec {
                // Long-run rate 0.2, bad spells of 20 samples.
                gilbert_elliott: Some(scenario::GilbertElliottSpec {
                    p_good_bad: 0.0125,
                    p_bad_good: 0.05,
                    loss_good: 0.0,
                    loss_bad: 1.0,
                }),
                ..none.clone()
            }),
        ),
        (
            "noise_gaussian",
            Some(EffectsSpec {
                noise: Some(NoiseSpec {
                    kind: NoiseKind::Gaussian,
                    position: 1e-3,
                    velocity: 1e-3,
                    received: 1e-3,
                }),
                ..none.clone()
            }),
        ),
        (
            "quantisation_uniform",
            Some(EffectsSpec {
                quantisation: Some(QuantSpec::Uniform { step: 1e-3 }),
                ..none.clone()
            }),
        ),
        (
            "quantisation_log",
            Some(EffectsSpec {
                quantisation: Some(QuantSpec::Logarithmic { ratio: 0.9 }),
                ..none.clone()
            }),
        ),
        (
            "actuator",
            Some(EffectsSpec {
                rate_limit: Some(50.0),
                actuator_lag: Some(0.01),
                ..none.clone()
            }),
        ),
        (
            "world_continuous",
            Some(EffectsSpec {
                world: World::Continuous,
                ..none.clone()
            }),
        ),
    ];
    for (label, e) in cases {
        let mut sc = base.clone();
        sc.effects = e;
        let p = scenario::validate(&sc).unwrap();
        group.throughput(Throughput::Elements((p.n() * p.steps) as u64));
        let mut ws = Workspace::new();
        group.bench_with_input(BenchmarkId::from_parameter(label), &p, |b, p| {
            b.iter(|| sim::simulate(p, &mut ws, None))
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = one_run, one_run_per_size, lanes_per_size, lanes_per_law, small_sweep, effects
}
criterion_main!(benches);

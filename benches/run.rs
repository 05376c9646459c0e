//! One run of the closed loop: the peers' scenario (n = 7, 20,000 steps), per plant,
//! reference and switching term. Throughput in agent-steps.

use std::path::Path;

use consensus_mc::scenario::{self, ReferenceKind, SwitchingSpec};
use consensus_mc::sim::{self, Workspace};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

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
    let manip = consensus_mc::reproduce::CASES[0];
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

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = one_run
}
criterion_main!(benches);

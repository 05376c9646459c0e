//! Implementation effects (`docs/effects.md`), each against a case computed by hand:
//! - at zero levels the effect stage hands the law exactly the ideal loop's values, so every
//!   scenario file and every baseline law gives the ideal metrics bit for bit;
//! - a delay of `d` samples: the law's reference equals the one computed from the traced
//!   positions, the neighbours' shifted by `d` samples (the initial positions before `t = 0`);
//! - `p_loss = 1` on every edge: the run of the same gains on a graph without edges;
//! - a uniform quantiser with step `q -> 0` approaches the ideal loop;
//! - the actuator's rate limit and lag: the input the plant received, read back from the
//!   velocities (`b = 1`, `tau = 0`, exact update `v_{k+1} = v_k + h u_k`), follows the
//!   recurrences of `docs/effects.md` from the traced computed inputs;
//! - the noise and loss streams: the same run twice gives the same bits, another seed other
//!   bits, and a sweep gives the same bytes on 1 and 2 threads;
//! - bad input names the key.

mod common;
use common::{load, run_cli, run_traced, tmpdir, validate};
use consensus_mc::fastmath::MathMode;
use consensus_mc::problem::Problem;
use consensus_mc::scenario::{
    self, ControllerSpec, DelayPerEdge, DelaySpec, EffectsSpec, LawSpec, NoiseKind, NoiseSpec,
    OneOrEach, ParamSpec, PerAgent, QuantSpec, Realisation, Scenario,
};
use consensus_mc::sim::{self, RunMetrics, Workspace};

fn with_effects(sc: &Scenario, e: EffectsSpec) -> Scenario {
    let mut s = sc.clone();
    s.effects = Some(e);
    s
}

/// Every effect present at level zero.
fn zero_levels() -> EffectsSpec {
    EffectsSpec {
        seed: 11,
        stream: 3,
        delay: Some(DelaySpec {
            samples: 0.0,
            per_edge: DelayPerEdge::Constant,
        }),
        p_loss: Some(0.0),
        noise: Some(NoiseSpec {
            kind: NoiseKind::Gaussian,
            position: 0.0,
            velocity: 0.0,
            received: 0.0,
        }),
        ..EffectsSpec::default()
    }
}

/// The metrics and the final state, as bits.
fn bits(p: &Problem) -> (String, Vec<u64>) {
    let mut ws = Workspace::new();
    let m = sim::simulate(p, &mut ws, None);
    let state = ws.x().iter().chain(ws.v()).map(|x| x.to_bits()).collect();
    (format!("{m:?}"), state)
}

/// The metrics that describe the trajectory (not the conditions, which depend on the graph).
fn trajectory(m: &RunMetrics) -> Vec<u64> {
    [
        m.final_disagreement,
        m.v_lo,
        m.v_hi,
        m.peak_abs_u,
        m.chattering,
        m.switch_rate,
        m.control_energy,
        m.final_speed_error,
        m.consensus_time.unwrap_or(-1.0),
        m.sliding_time.unwrap_or(-1.0),
        m.iae.unwrap_or(-1.0),
    ]
    .iter()
    .map(|x| x.to_bits())
    .collect()
}

#[test]
fn zero_levels_are_the_ideal_loop_bit_for_bit() {
    for name in common::SCENARIOS {
        let (sc, p) = load(name);
        let q = validate(&with_effects(&sc, zero_levels()));
        assert!(q.effects.is_some());
        assert_eq!(bits(&p), bits(&q), "{name}");
    }
    // Every baseline law, on a scenario of the double integrator.
    let (sc, _) = load("thm2_asymmetric");
    for law in [
        r#"{"kind": "saturated_pd"}"#,
        r#"{"kind": "ren2008_bounded"}"#,
        r#"{"kind": "ren2008_relative"}"#,
        r#"{"kind": "velocity_free_bounded"}"#,
        r#"{"kind": "liu2016_fixed_time"}"#,
    ] {
        let mut s = sc.clone();
        s.controller = ControllerSpec {
            law: serde_json::from_str::<LawSpec>(law).unwrap(),
            reference: None,
            switching: Default::default(),
            params: None,
        };
        let p = validate(&s);
        let q = validate(&with_effects(&s, zero_levels()));
        assert_eq!(bits(&p), bits(&q), "{law}");
    }
}

/// An effect that changes the loop takes the run out of every theorem; effects that change
/// nothing (every level zero: the ideal loop bit for bit) leave its conditions as they are.
#[test]
fn effects_are_no_theorem() {
    let (sc, p) = load("thm1_symmetric");
    let c = consensus_mc::conditions::evaluate(&p);
    assert!(c.proven && c.theorem);
    let q = validate(&with_effects(&sc, zero_levels()));
    let z = consensus_mc::conditions::evaluate(&q);
    assert!(z.proven && z.theorem);
    assert!(!z.notes.iter().any(|n| n.contains("no theorem")));
    let lossy = EffectsSpec {
        p_loss: Some(0.1),
        ..zero_levels()
    };
    let q = validate(&with_effects(&sc, lossy));
    let c = consensus_mc::conditions::evaluate(&q);
    assert!(!c.proven && !c.theorem);
    assert!(c.notes.iter().any(|n| n.contains("no theorem")));
}

/// thm1 in exact math on a shorter horizon.
fn exact_short(name: &str, horizon: f64) -> Scenario {
    let (mut sc, _) = load(name);
    sc.math = MathMode::Exact;
    sc.horizon = horizon;
    sc
}

#[test]
fn delay_feeds_the_law_shifted_positions() {
    for (d, per_edge) in [
        (0u32, DelayPerEdge::Constant),
        (3, DelayPerEdge::Constant),
        (40, DelayPerEdge::Constant),
        (25, DelayPerEdge::Uniform),
    ] {
        let sc = with_effects(
            &exact_short("thm1_symmetric", 1.0),
            EffectsSpec {
                seed: 5,
                delay: Some(DelaySpec {
                    samples: d as f64,
                    per_edge,
                }),
                ..EffectsSpec::default()
            },
        );
        let p = validate(&sc);
        let delays = p.effects.as_ref().unwrap().delays.clone();
        assert!(delays.iter().all(|&x| x <= d));
        if per_edge == DelayPerEdge::Uniform {
            assert!(delays.iter().any(|&x| x != delays[0]), "{delays:?}");
        }
        let (_, tr) = run_traced(&p);
        let n = p.n();
        let steps = p.steps;
        assert_eq!(tr.len(), n * steps);
        let x = |k: usize, i: usize| tr.x[k * n + i];
        let (rp, cols, w) = (p.graph.row_ptr(), p.graph.cols32(), p.graph.weights());
        let g = &p.gains;
        // The largest |r - r(shift)| over the run, for each edge's delay plus `extra`.
        let worst = |extra: usize| {
            let mut worst = 0.0f64;
            for k in 0..steps {
                for i in 0..n {
                    let mut eta = 0.0;
                    for e in rp[i]..rp[i + 1] {
                        let back = k.saturating_sub(delays[e] as usize + extra);
                        eta += (x(k, i) - x(back, cols[e] as usize)) * w[e];
                    }
                    let r = g.v_r - (eta * g.kap[i]).tanh() * g.m;
                    worst = worst.max((r - tr.r[k * n + i]).abs());
                }
            }
            worst
        };
        let (right, wrong) = (worst(0), worst(1));
        assert!(right <= 1e-15, "delay {d}: |r - r_shifted| up to {right}");
        // One sample more is another loop: the check can tell.
        assert!(
            wrong > 1e-6,
            "delay {d}: a shift of one more sample fits too ({wrong})"
        );
    }
}

#[test]
fn a_delay_changes_the_run() {
    let sc = exact_short("thm1_symmetric", 5.0);
    let p = validate(&sc);
    let q = validate(&with_effects(
        &sc,
        EffectsSpec {
            delay: Some(DelaySpec {
                samples: 20.0,
                per_edge: DelayPerEdge::Constant,
            }),
            ..EffectsSpec::default()
        },
    ));
    assert_ne!(bits(&p).1, bits(&q).1);
}

/// The run's gains as explicit parameters, so that a scenario on another graph keeps them.
fn explicit(p: &Problem) -> ParamSpec {
    ParamSpec::Explicit {
        m: p.gains.m,
        alpha: PerAgent::Each(p.gains.alpha.clone()),
        z: PerAgent::Each(p.gains.z.clone()),
        k: PerAgent::Each(p.gains.k.clone()),
        gamma: PerAgent::Each(p.gains.gamma.clone()),
    }
}

#[test]
fn total_loss_is_a_graph_without_edges() {
    for name in ["thm1_symmetric", "cor1_filtered", "thm2_asymmetric"] {
        let (sc, p) = load(name);
        let mut lossy = with_effects(
            &sc,
            EffectsSpec {
                seed: 9,
                p_loss: Some(1.0),
                ..EffectsSpec::default()
            },
        );
        lossy.controller.params = Some(explicit(&p));
        let mut alone = sc.clone();
        alone.controller.params = Some(explicit(&p));
        alone.graph.edges.clear();
        let (a, b) = (validate(&lossy), validate(&alone));
        let (mut wa, mut wb) = (Workspace::new(), Workspace::new());
        let ma = sim::simulate(&a, &mut wa, None);
        let mb = sim::simulate(&b, &mut wb, None);
        assert_eq!(trajectory(&ma), trajectory(&mb), "{name}");
        assert_eq!(wa.x(), wb.x(), "{name}");
        assert_eq!(wa.v(), wb.v(), "{name}");
        // And some loss is neither.
        let mut some = lossy.clone();
        some.effects.as_mut().unwrap().p_loss = Some(0.5);
        let mut ws = Workspace::new();
        sim::simulate(&validate(&some), &mut ws, None);
        assert_ne!(ws.x(), wa.x(), "{name}");
    }
}

#[test]
fn fine_quantisation_approaches_the_ideal_loop() {
    // The boundary layer makes the law continuous, so the state depends continuously on
    // what the law reads.
    let sc = exact_short("boundary_layer", 10.0);
    let mut ws = Workspace::new();
    sim::simulate(&validate(&sc), &mut ws, None);
    let ideal: Vec<f64> = ws.x().iter().chain(ws.v()).copied().collect();
    let mut errors = Vec::new();
    for q in [1e-2, 1e-5, 1e-8, 1e-11] {
        let s = with_effects(
            &sc,
            EffectsSpec {
                quantisation: Some(QuantSpec::Uniform { step: q }),
                ..EffectsSpec::default()
            },
        );
        let mut ws = Workspace::new();
        sim::simulate(&validate(&s), &mut ws, None);
        let err = ws
            .x()
            .iter()
            .chain(ws.v())
            .zip(&ideal)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        errors.push(err);
    }
    assert!(errors[0] > 0.0, "{errors:?}");
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
    assert!(errors[3] < 1e-6, "{errors:?}");
}

#[test]
fn quantisers() {
    use sim::effects::quantise;
    let u = QuantSpec::Uniform { step: 0.25 };
    assert_eq!(quantise(&u, 0.3), 0.25);
    assert_eq!(quantise(&u, -0.4), -0.5);
    assert_eq!(quantise(&u, 0.125), 0.25); // half away from zero
    let l = QuantSpec::Logarithmic { ratio: 0.5 };
    assert_eq!(quantise(&l, 0.0), 0.0);
    assert_eq!(quantise(&l, 1.0), 1.0);
    assert_eq!(quantise(&l, 3.0), 4.0); // ln 3 / ln 2 = 1.58 -> 2^2
    assert_eq!(quantise(&l, -0.3), -0.25); // ln 0.3 / ln 0.5 = 1.74 -> 0.5^2
    for x in [1e-6, 0.01, 0.7, 3.3, 1e4] {
        let rel = (quantise(&l, x) - x).abs() / x;
        assert!(rel <= 0.5f64.powf(-0.5) - 1.0 + 1e-12, "{x}: {rel}");
    }
}

/// thm1 with `b = 1`, `tau = 0` everywhere: the plant's update is `v_{k+1} = v_k + h u_k`.
fn nominal(horizon: f64) -> Scenario {
    let mut sc = exact_short("thm1_symmetric", horizon);
    sc.uncertainty.b = OneOrEach::All(Realisation::Constant { value: 1.0 });
    sc.uncertainty.tau = OneOrEach::All(Realisation::Constant { value: 0.0 });
    sc
}

/// The inputs the plant received, from the traced velocities, and the computed ones.
fn applied_and_computed(sc: &Scenario) -> (Vec<Vec<f64>>, Vec<Vec<f64>>, usize) {
    let p = validate(sc);
    let (_, tr) = run_traced(&p);
    let (n, h) = (p.n(), p.h);
    let steps = tr.len() / n;
    let mut applied = vec![Vec::new(); n];
    let mut computed = vec![Vec::new(); n];
    for i in 0..n {
        for k in 0..steps - 1 {
            applied[i].push((tr.v[(k + 1) * n + i] - tr.v[k * n + i]) / h);
            computed[i].push(tr.u[k * n + i]);
        }
    }
    (applied, computed, n)
}

#[test]
fn rate_limit_and_lag_shape_the_applied_input() {
    let h = 1e-3;
    for (rate, lag) in [
        (Some(20.0), None),
        (None, Some(0.05)),
        (Some(30.0), Some(0.02)),
    ] {
        let sc = with_effects(
            &nominal(2.0),
            EffectsSpec {
                rate_limit: rate,
                actuator_lag: lag,
                ..EffectsSpec::default()
            },
        );
        let (applied, computed, n) = applied_and_computed(&sc);
        let c = lag.map(|t: f64| 1.0 - (-h / t).exp());
        let mut worst = 0.0f64;
        let mut moved = 0.0f64;
        for i in 0..n {
            let mut a = 0.0;
            for (k, &u) in computed[i].iter().enumerate() {
                let target = match c {
                    Some(c) => a + (u - a) * c,
                    None => u,
                };
                a = match rate {
                    Some(r) => a + (target - a).clamp(-r * h, r * h),
                    None => target,
                };
                worst = worst.max((a - applied[i][k]).abs());
                moved = moved.max((u - a).abs());
            }
        }
        // The velocity difference divided by h carries rounding of about 1e-16 / 1e-3.
        assert!(worst < 1e-9, "{rate:?} {lag:?}: {worst}");
        // And the actuator did shape the input.
        assert!(moved > 0.1, "{rate:?} {lag:?}: {moved}");
    }
}

fn noisy(seed: u64) -> EffectsSpec {
    EffectsSpec {
        seed,
        stream: 8,
        p_loss: Some(0.3),
        noise: Some(NoiseSpec {
            kind: NoiseKind::Uniform,
            position: 1e-3,
            velocity: 1e-3,
            received: 2e-3,
        }),
        ..EffectsSpec::default()
    }
}

#[test]
fn noise_and_loss_are_reproducible_and_keyed_by_the_seed() {
    let (sc, _) = load("thm2_asymmetric");
    let a = bits(&validate(&with_effects(&sc, noisy(1))));
    let b = bits(&validate(&with_effects(&sc, noisy(1))));
    let c = bits(&validate(&with_effects(&sc, noisy(2))));
    assert_eq!(a, b);
    assert_ne!(a.1, c.1);
    // A workspace reused after another run gives the same bits.
    let mut ws = Workspace::new();
    sim::simulate(&validate(&with_effects(&sc, noisy(2))), &mut ws, None);
    let m = sim::simulate(&validate(&with_effects(&sc, noisy(1))), &mut ws, None);
    assert_eq!(format!("{m:?}"), a.0);
}

#[test]
fn uniform_delays_are_drawn_in_range() {
    let n = 30;
    let (mut sc, _) = load("thm1_symmetric");
    sc.graph.n = n;
    sc.graph.edges = (0..n)
        .flat_map(|j| (0..n).filter(move |&i| i != j).map(move |i| (j, i, 0.1)))
        .collect();
    sc.initial.x = vec![0.0; n];
    sc.initial.v = vec![0.0; n];
    sc.uncertainty.b = OneOrEach::All(Realisation::Constant { value: 1.0 });
    sc.uncertainty.tau = OneOrEach::All(Realisation::Constant { value: 0.0 });
    let sc = with_effects(
        &sc,
        EffectsSpec {
            seed: 4,
            delay: Some(DelaySpec {
                samples: 10.0,
                per_edge: DelayPerEdge::Uniform,
            }),
            ..EffectsSpec::default()
        },
    );
    let d = validate(&sc).effects.unwrap().delays;
    assert_eq!(d.len(), n * (n - 1));
    assert!(d.iter().all(|&x| x <= 10));
    assert!((0..=10).all(|v| d.contains(&v)));
    // Mean of 870 draws of U{0..10}: 5 with standard error sqrt(10/870) = 0.107.
    let mean = d.iter().map(|&x| x as f64).sum::<f64>() / d.len() as f64;
    assert!((mean - 5.0).abs() < 0.6, "{mean}");
}

#[test]
fn lanes_take_runs_with_effects_apart_from_ideal_ones() {
    let (sc, p) = load("thm1_symmetric");
    let q = validate(&with_effects(&sc, noisy(4)));
    assert!(sim::lanes::compatible(&q, &q));
    assert!(sim::lanes::compatible(&p, &p));
    assert!(!sim::lanes::compatible(&p, &q));
    let mut lw = sim::lanes::LaneWorkspace::default();
    assert!(sim::simulate_lanes(&[&p, &q], &mut lw).is_none());
    // In lanes, each run is what `simulate` gives alone (tests/lanes.rs: every effect).
    let r = validate(&with_effects(&sc, noisy(5)));
    let got = sim::simulate_lanes(&[&q, &r], &mut lw).expect("a group with effects");
    assert_eq!(format!("{:?}", got[0].as_ref().unwrap()), bits(&q).0);
    assert_eq!(format!("{:?}", got[1].as_ref().unwrap()), bits(&r).0);
    assert_ne!(bits(&q).0, bits(&r).0);
}

const SWEEP: &str = r#"
name = "effects_threads"
seed = 3
runs = 6
step = 1e-3
horizon = 4.0

[plant]
kind = "double_integrator"

[limits]
v_min = -1.0
v_max = 1.5
u_max = 2.0
b_min = 0.8
b_max = 1.2
tau_max = 0.3

[graph]
family = "strongly_connected"
n = { choice = [4, 6] }
p = 0.4

[uncertainty]
b = { kind = "sines" }
tau = { kind = "adversarial" }

[design]
alpha = 0.5
m = 0.6
k = 0.5

[initial]
x_spread = 1.0
velocity = "uniform"

[effects]
delay = [0, 5]
delay_per_edge = "uniform"
p_loss = { uniform = [0.0, 0.4] }
noise = "gaussian"
noise_position = 1e-3
noise_received = 1e-3
quantisation = "uniform"
quantisation_step = 1e-3
rate_limit = 50.0
actuator_lag = 0.01

[[variants]]
label = "tanh_sign"
reference = "tanh"

[[variants]]
label = "pd"
law = { kind = "saturated_pd" }
"#;

#[test]
fn a_sweep_with_effects_is_the_same_on_any_thread_count() {
    let dir = tmpdir("effects-threads");
    let sweep = dir.join("s.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let mut files = Vec::new();
    for t in ["1", "2"] {
        let out = dir.join(format!("t{t}.arrow"));
        run_cli(&[
            "run",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            t,
            "--quiet",
        ]);
        files.push(std::fs::read(&out).unwrap());
    }
    assert_eq!(files[0], files[1]);
    // The rows carry the levels.
    let out = dir.join("t1.arrow");
    let f = std::fs::File::open(&out).unwrap();
    let r = arrow_ipc::reader::FileReader::try_new(f, None).unwrap();
    let schema = r.schema();
    for c in [
        "delay",
        "mean_delay",
        "p_loss",
        "noise_position",
        "quantisation_level",
        "rate_limit",
        "actuator_lag",
    ] {
        assert!(schema.field_with_name(c).is_ok(), "{c}");
    }
}

#[test]
fn bad_effects_in_a_scenario_name_the_key() {
    let (sc, _) = load("thm1_symmetric");
    let cases: Vec<(EffectsSpec, &str)> = vec![
        (
            EffectsSpec {
                delay: Some(DelaySpec {
                    samples: -1.0,
                    per_edge: DelayPerEdge::Constant,
                }),
                ..Default::default()
            },
            "effects.delay.samples",
        ),
        (
            EffectsSpec {
                delay: Some(DelaySpec {
                    samples: 2.5,
                    per_edge: DelayPerEdge::Constant,
                }),
                ..Default::default()
            },
            "effects.delay.samples",
        ),
        (
            EffectsSpec {
                delay: Some(DelaySpec {
                    samples: 1e6,
                    per_edge: DelayPerEdge::Uniform,
                }),
                ..Default::default()
            },
            "effects.delay.samples",
        ),
        (
            EffectsSpec {
                p_loss: Some(1.5),
                ..Default::default()
            },
            "effects.p_loss",
        ),
        (
            EffectsSpec {
                p_loss: Some(-0.1),
                ..Default::default()
            },
            "effects.p_loss",
        ),
        (
            EffectsSpec {
                noise: Some(NoiseSpec {
                    kind: NoiseKind::Gaussian,
                    position: 0.0,
                    velocity: -1.0,
                    received: 0.0,
                }),
                ..Default::default()
            },
            "effects.noise.velocity",
        ),
        (
            EffectsSpec {
                quantisation: Some(QuantSpec::Uniform { step: 0.0 }),
                ..Default::default()
            },
            "effects.quantisation.step",
        ),
        (
            EffectsSpec {
                quantisation: Some(QuantSpec::Logarithmic { ratio: 1.5 }),
                ..Default::default()
            },
            "effects.quantisation.ratio",
        ),
        (
            EffectsSpec {
                rate_limit: Some(0.0),
                ..Default::default()
            },
            "effects.rate_limit",
        ),
        (
            EffectsSpec {
                actuator_lag: Some(f64::NAN),
                ..Default::default()
            },
            "effects.actuator_lag",
        ),
    ];
    for (e, key) in cases {
        let err = scenario::validate(&with_effects(&sc, e.clone()))
            .expect_err(&format!("{e:?} accepted"));
        assert_eq!(err.field, key, "{err}");
    }
    // An unknown key is a parse error that names it.
    let text = serde_json::to_string(&sc).unwrap().replacen(
        "\"step\":",
        "\"effects\": {\"dealy\": {\"samples\": 2}}, \"step\":",
        1,
    );
    let err = scenario::parse(&text, "x.json".as_ref()).unwrap_err();
    assert!(err.to_string().contains("dealy"), "{err}");
}

#[test]
fn bad_effects_in_a_sweep_name_the_key_and_line() {
    let cases = [
        ("delay = -2", "effects.delay"),
        ("delay = 20000", "effects.delay"),
        ("p_loss = [0.0, 1.2]", "effects.p_loss"),
        ("noise_position = -0.1", "effects.noise_position"),
        ("noise = \"pink\"", "effects.noise"),
        ("delay_per_edge = \"poisson\"", "effects.delay_per_edge"),
        ("quantisation_step = 0.1", "effects.quantisation"),
        (
            "quantisation = \"uniform\"\nquantisation_ratio = 0.5",
            "effects.quantisation_step",
        ),
        (
            "quantisation = \"logarithmic\"\nquantisation_ratio = 1.0",
            "effects.quantisation_ratio",
        ),
        ("rate_limit = 0", "effects.rate_limit"),
        (
            "actuator_lag = { uniform = [-1.0, 1.0] }",
            "effects.actuator_lag",
        ),
        ("dealy = 3", "effects.dealy"),
    ];
    let head = SWEEP.split("[effects]").next().unwrap();
    let tail = SWEEP.split("[effects]").nth(1).unwrap();
    let variants = &tail[tail.find("[[variants]]").unwrap()..];
    for (line, key) in cases {
        let text = format!("{head}[effects]\n{line}\n\n{variants}");
        let err = consensus_mc::sweep::Sweep::parse(&text, "s.toml".as_ref())
            .expect_err(&format!("`{line}` accepted"));
        let msg = err.to_string();
        assert!(msg.contains(key), "`{line}`: {msg}");
        assert!(msg.contains("s.toml"), "`{line}`: {msg}");
    }
}

#[test]
fn the_robustness_report_reads_one_effect_per_file() {
    let dir = tmpdir("effects-robustness");
    // Two levels of packet loss, the most severe losing every message: no consensus there.
    let text = SWEEP
        .replace("name = \"effects_threads\"", "name = \"loss_levels\"")
        .replace("runs = 6", "runs = 4")
        .replace("horizon = 4.0", "horizon = 40.0");
    let head = text.split("[effects]").next().unwrap();
    let tail = text.split("[effects]").nth(1).unwrap();
    let variants = &tail[tail.find("[[variants]]").unwrap()..];
    let sweep = dir.join("loss.toml");
    std::fs::write(
        &sweep,
        format!("# Packet loss, two levels.\n{head}[effects]\np_loss = [1.0, 0.0]\n\n{variants}"),
    )
    .unwrap();
    let out = dir.join("loss.arrow");
    run_cli(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let report = dir.join("report");
    run_cli(&[
        "robustness",
        out.to_str().unwrap(),
        "--out",
        report.to_str().unwrap(),
    ]);
    let md = std::fs::read_to_string(report.join("README.md")).unwrap();
    assert!(md.contains("Packet loss, two levels."), "{md}");
    // Levels in order of severity: 0 first, then 1.
    let rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| `tanh_sign` | "))
        .collect();
    assert_eq!(rows.len(), 2, "{md}");
    assert!(rows[0].starts_with("| `tanh_sign` | 0 |"), "{}", rows[0]);
    assert!(rows[1].starts_with("| `tanh_sign` | 1 |"), "{}", rows[1]);
    // Without loss every run reaches consensus in 40 s; without any message none does: it is
    // lost at p_loss = 1.
    let lost = md
        .lines()
        .find(|l| l.starts_with("| `p_loss` | `tanh_sign` |"))
        .unwrap();
    assert!(lost.ends_with("| 1 (0.0 % (0.0 – 49.0)) |"), "{lost}");
    // A file whose grid is not one effect is refused with the reason.
    let plain = dir.join("plain.toml");
    std::fs::write(
        &plain,
        SWEEP.split("[effects]").next().unwrap().to_string() + variants,
    )
    .unwrap();
    let plain_out = dir.join("plain.arrow");
    run_cli(&[
        "run",
        plain.to_str().unwrap(),
        "--out",
        plain_out.to_str().unwrap(),
        "--quiet",
    ]);
    let r = common::bin()
        .args([
            "robustness",
            plain_out.to_str().unwrap(),
            "--out",
            dir.join("r2").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("exactly one grid axis"), "{err}");
}

//! The continuous world (`docs/effects.md`, The world between samples): the plant sees
//! `b(t)` and `tau(t)` inside the step while the controller holds `u`. Each piece against an
//! independent computation:
//! - a signal's moments over a step against composite Gauss-Legendre quadrature, split at
//!   the switching times;
//! - the double integrator's step against a fine RK4 integration of the same ODE;
//! - the adversarial disturbance's sign change inside a step against the case worked by hand
//!   and, with a varying `b`, against a fine integration that re-reads the sign at every
//!   sub-step;
//! - the manipulator: constant signals give the held step bit for bit, a switch inside the
//!   step and an adversarial crossing against fine integrations;
//! - whole runs: a scenario and a sweep with `world = "continuous"` (a grid axis pairs the two
//!   worlds on the same runs), "no theorem covers it" in the conditions, and bad input naming
//!   the key.

mod common;
use common::{load, rel, run, run_cli, tmpdir, validate};
use consensus_mc::plant::{DoubleIntegrator, Manipulator, Plant};
use consensus_mc::scenario::{self, EffectsSpec, World};
use consensus_mc::uncertainty::Signal;

/// `int_a^b f` by 16-point Gauss-Legendre on `pieces` equal sub-intervals.
fn quad(f: &dyn Fn(f64) -> f64, a: f64, b: f64, pieces: usize) -> f64 {
    // Nodes and weights of the 16-point rule on [-1, 1] (Abramowitz and Stegun, 25.4).
    const X: [f64; 8] = [
        0.095_012_509_837_637_44,
        0.281_603_550_779_258_9,
        0.458_016_777_657_227_4,
        0.617_876_244_402_643_7,
        0.755_404_408_355_003,
        0.865_631_202_387_831_7,
        0.944_575_023_073_232_6,
        0.989_400_934_991_649_9,
    ];
    const W: [f64; 8] = [
        0.189_450_610_455_068_5,
        0.182_603_415_044_923_6,
        0.169_156_519_395_002_5,
        0.149_595_988_816_576_7,
        0.124_628_971_255_533_9,
        0.095_158_511_682_492_78,
        0.062_253_523_938_647_89,
        0.027_152_459_411_754_09,
    ];
    let w = (b - a) / pieces as f64;
    let mut s = 0.0;
    for p in 0..pieces {
        let (lo, hi) = (a + p as f64 * w, a + (p + 1) as f64 * w);
        let (m, r) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        for k in 0..8 {
            s += W[k] * r * (f(m + r * X[k]) + f(m - r * X[k]));
        }
    }
    s
}

/// The two moments by quadrature, split at the signal's switching times inside the step.
fn moments_by_quadrature(sig: &Signal, t: f64, s: f64) -> (f64, f64) {
    let mut cuts = vec![t];
    sig.breaks(t, t + s, &mut cuts);
    cuts.push(t + s);
    let (mut m1, mut m2) = (0.0, 0.0);
    for w in cuts.windows(2) {
        // Inside a piece a switching signal is at one level: read it at the middle.
        let mid = 0.5 * (w[0] + w[1]);
        let f = |r: f64| match sig {
            Signal::Switching { .. } => sig.eval(mid, 0.0),
            _ => sig.eval(r, 0.0),
        };
        m1 += quad(&f, w[0], w[1], 8);
        m2 += quad(&|r| (t + s - r) * f(r), w[0], w[1], 8);
    }
    (m1, m2)
}

fn sines(offset: f64, terms: &[(f64, f64, f64)]) -> Signal {
    Signal::Sines {
        offset,
        terms: terms.to_vec(),
    }
}

#[test]
fn moments_equal_quadrature() {
    let signals = [
        Signal::Constant(-0.7),
        // Frequencies 0, tiny (the series branch), moderate and fast against the step.
        sines(1.0, &[(0.2, 1.0, 0.3)]),
        sines(0.1, &[(0.5, 0.0, 1.1), (0.3, 1e-7, 0.2), (0.2, 40.0, -0.5)]),
        sines(0.0, &[(0.4, -3.0, 2.0), (0.1, 500.0, 0.0)]),
        Signal::Switching {
            times: vec![0.2503, 0.2507, 0.2507, 0.9],
            levels: vec![1.2, 0.8, 5.0, -0.4, 1.0],
        },
    ];
    for sig in &signals {
        for &(t, s) in &[(0.25, 0.001), (0.25, 0.01), (3.0, 0.1), (0.0, 1e-6)] {
            let (m1, m2) = sig.moments(t, s, 0.0);
            let (q1, q2) = moments_by_quadrature(sig, t, s);
            // Scaled by the size of the moments of the signal's range (the quadrature's
            // rounding is about 1e-16 of those).
            let (lo, hi) = sig.range();
            let scale = lo.abs().max(hi.abs()).max(1e-300);
            assert!(
                (m1 - q1).abs() <= 1e-13 * scale * s,
                "{sig:?} t {t} s {s}: first moment {m1} vs {q1}"
            );
            assert!(
                (m2 - q2).abs() <= 1e-13 * scale * s * s,
                "{sig:?} t {t} s {s}: second moment {m2} vs {q2}"
            );
        }
    }
}

/// `(x, v)` after `len` from `t` under `dv/dt = a(t, v)`, by RK4 with `steps` sub-steps.
fn fine(
    a: &dyn Fn(f64, f64, f64) -> f64,
    x: f64,
    v: f64,
    t: f64,
    len: f64,
    steps: usize,
) -> (f64, f64) {
    let dt = len / steps as f64;
    let (mut x, mut v) = (x, v);
    for k in 0..steps {
        let s = t + k as f64 * dt;
        let (k1x, k1v) = (v, a(s, x, v));
        let (k2x, k2v) = (
            v + 0.5 * dt * k1v,
            a(s + 0.5 * dt, x + 0.5 * dt * k1x, v + 0.5 * dt * k1v),
        );
        let (k3x, k3v) = (
            v + 0.5 * dt * k2v,
            a(s + 0.5 * dt, x + 0.5 * dt * k2x, v + 0.5 * dt * k2v),
        );
        let (k4x, k4v) = (v + dt * k3v, a(s + dt, x + dt * k3x, v + dt * k3v));
        x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    (x, v)
}

#[test]
fn the_double_integrator_step_is_exact_under_sines() {
    let b = sines(1.0, &[(0.3, 7.0, 0.4), (0.1, 0.5, 2.0)]);
    let tau = sines(-0.2, &[(0.5, 20.0, 1.0)]);
    let (x, v, u, t, h) = (0.3, -0.8, 1.7, 2.0, 0.05);
    let (xc, vc) = DoubleIntegrator.step_world(0, x, v, u, &b, &tau, t, h);
    let (xf, vf) = fine(
        &|s, _, _| b.eval(s, 0.0) * u + tau.eval(s, 0.0),
        x,
        v,
        t,
        h,
        2000,
    );
    assert!(
        (xc - xf).abs() < 1e-14 && (vc - vf).abs() < 1e-14,
        "{xc} {vc} vs {xf} {vf}"
    );
    // The held step differs by the signals' variation over the step (far above rounding).
    let (xh, vh) =
        DoubleIntegrator.step(0, x, v, u, b.eval(t, 0.0), tau.eval(t, 0.0), h, 0.5 * h * h);
    assert!((vh - vf).abs() > 1e-4, "held {vh} vs {vf}");
    assert!((xh - xf).abs() > 1e-6, "held {xh} vs {xf}");
}

#[test]
fn constant_signals_give_the_held_step() {
    let (b, tau) = (Signal::Constant(1.3), Signal::Constant(-0.25));
    for &(x, v, u) in &[(0.3, -0.8, 1.7), (-2.0, 0.01, -0.4), (1e3, 3.0, 0.0)] {
        let h = 0.001;
        let (xc, vc) = DoubleIntegrator.step_world(0, x, v, u, &b, &tau, 1.0, h);
        let (xh, vh) = DoubleIntegrator.step(0, x, v, u, 1.3, -0.25, h, 0.5 * h * h);
        // The same values, summed in another order.
        assert!(
            rel(xc, xh) < 4e-16 && rel(vc, vh) < 4e-16,
            "{xc} {vc} vs {xh} {vh}"
        );
        let arm = Manipulator {
            phi: &[0.8],
            g: &[0.5],
        };
        // The manipulator: the same operations, so the same bits.
        let (xc, vc) = arm.step_world(0, x, v, u, &b, &tau, 1.0, h);
        let (xh, vh) = arm.step(0, x, v, u, 1.3, -0.25, h, 0.5 * h * h);
        assert_eq!((xc.to_bits(), vc.to_bits()), (xh.to_bits(), vh.to_bits()));
    }
}

#[test]
fn an_adversarial_sign_change_inside_the_step_is_located() {
    // Worked by hand: v = 0.001 above the centre 0, u = -1, b = 1, L = 0.5, h = 0.01. The
    // velocity falls at u b + L = -0.5 until it reaches 0 at s = 0.002, then at -1.5:
    // v(h) = -1.5 (0.008) = -0.012, x(h) - x = 0.001 (0.002) - 0.5 (0.002)^2 / 2
    // - 1.5 (0.008)^2 / 2 = 1e-6 - 4.8e-5 = -4.7e-5.
    let tau = Signal::Outward {
        level: 0.5,
        centre: 0.0,
    };
    let (x, v) =
        DoubleIntegrator.step_world(0, 2.0, 0.001, -1.0, &Signal::Constant(1.0), &tau, 0.0, 0.01);
    assert!((v + 0.012).abs() < 1e-17, "{v}");
    assert!((x - 2.0 + 4.7e-5).abs() < 1e-15, "{x}");
    // Held, the disturbance keeps pushing up for the whole step.
    let (_, vh) = DoubleIntegrator.step(0, 2.0, 0.001, -1.0, 1.0, 0.5, 0.01, 0.5e-4);
    assert!((vh + 0.004).abs() < 1e-15, "{vh}");
    // No crossing: the held sign for the whole step.
    let (_, v) =
        DoubleIntegrator.step_world(0, 0.0, 0.1, -1.0, &Signal::Constant(1.0), &tau, 0.0, 0.01);
    assert!((v - (0.1 - 0.005)).abs() < 1e-15, "{v}");
    // From the centre exactly: the velocity leaves in the direction of u b, the disturbance
    // with it.
    let (_, v) =
        DoubleIntegrator.step_world(0, 0.0, 0.0, 1.0, &Signal::Constant(2.0), &tau, 0.0, 0.01);
    assert!((v - 0.025).abs() < 1e-15, "{v}");
}

/// The sign of `v - c` re-read at every stage of a fine RK4 (the adversarial disturbance
/// approximated by brute force).
fn fine_outward(
    b: &Signal,
    level: f64,
    centre: f64,
    phi: f64,
    g: f64,
) -> impl Fn(f64, f64, f64, f64) -> f64 {
    move |s, x, v, u| {
        let d = v - centre;
        let sg = if d > 0.0 {
            1.0
        } else if d < 0.0 {
            -1.0
        } else {
            0.0
        };
        b.eval(s, 0.0) * u + level * sg - phi * v - g * x.sin()
    }
}

#[test]
fn adversarial_crossings_under_a_varying_b_match_a_fine_integration() {
    // b varies by 12 % over the step (w h = 0.03): the double integrator's step is exact for
    // any b; the manipulator's RK4 on the pieces adds a truncation of about
    // h^5 |d^4 b/dt^4| |u| / 2880 = 1e-10 (0.4) 81 (2) / 2880, 2e-12, below the tolerances.
    let b = sines(1.0, &[(0.4, 3.0, 0.0)]);
    let (level, centre) = (0.5, 0.2);
    let tau = Signal::Outward { level, centre };
    let (x, v, u, t, h) = (0.0, 0.2005, -2.0, 0.3, 0.01);
    let a = fine_outward(&b, level, centre, 0.0, 0.0);
    // The fine integration's error at the sign change is about one sub-step times the jump.
    let steps = 200_000;
    let (xf, vf) = fine(&|s, x, v| a(s, x, v, u), x, v, t, h, steps);
    let (xc, vc) = DoubleIntegrator.step_world(0, x, v, u, &b, &tau, t, h);
    let tol = 2.0 * level * h / steps as f64;
    assert!((vc - vf).abs() < tol, "{vc} vs {vf}");
    assert!((xc - xf).abs() < tol * h, "{xc} vs {xf}");
    // The manipulator, the same crossing with damping and gravity.
    let (phi, g) = (0.8, 0.5);
    let arm = Manipulator {
        phi: &[phi],
        g: &[g],
    };
    let a = fine_outward(&b, level, centre, phi, g);
    let (xf, vf) = fine(&|s, x, v| a(s, x, v, u), x, v, t, h, steps);
    let (xc, vc) = arm.step_world(0, x, v, u, &b, &tau, t, h);
    assert!((vc - vf).abs() < tol, "{vc} vs {vf}");
    assert!((xc - xf).abs() < tol * h, "{xc} vs {xf}");
}

#[test]
fn the_manipulator_splits_its_step_at_a_switch() {
    let b = Signal::Switching {
        times: vec![1.0037],
        levels: vec![1.0, 0.4],
    };
    let tau = Signal::Switching {
        times: vec![1.0061, 1.0062],
        levels: vec![0.0, 0.3, -0.3],
    };
    let (phi, g) = (0.8, 0.5);
    let arm = Manipulator {
        phi: &[phi],
        g: &[g],
    };
    let (x, v, u, t, h) = (0.4, -0.3, 1.5, 1.0, 0.01);
    let (xc, vc) = arm.step_world(0, x, v, u, &b, &tau, t, h);
    // Fine RK4 on each piece between the switches.
    let (mut xf, mut vf) = (x, v);
    let cuts = [t, 1.0037, 1.0061, 1.0062, t + h];
    for w in cuts.windows(2) {
        let mid = 0.5 * (w[0] + w[1]);
        let (bl, tl) = (b.eval(mid, 0.0), tau.eval(mid, 0.0));
        (xf, vf) = fine(
            &|_, x, v| bl * u + tl - phi * v - g * x.sin(),
            xf,
            vf,
            w[0],
            w[1] - w[0],
            1000,
        );
    }
    // RK4's truncation on pieces of at most 3.8 ms: (3.8e-3)^5 = 8e-13 times derivatives of
    // the flow below 0.1 on this arm.
    assert!(
        (xc - xf).abs() < 1e-13 && (vc - vf).abs() < 1e-13,
        "{xc} {vc} vs {xf} {vf}"
    );
    // Held at the sample's levels the step misses both switches.
    let (_, vh) = arm.step(0, x, v, u, 1.0, 0.0, h, 0.5 * h * h);
    assert!((vh - vf).abs() > 1e-3, "{vh} vs {vf}");
}

fn continuous() -> EffectsSpec {
    EffectsSpec {
        world: World::Continuous,
        ..EffectsSpec::default()
    }
}

#[test]
fn a_continuous_run_is_close_to_the_held_one_and_covered_by_no_theorem() {
    // thm1: sines in b and tau. The two worlds differ by the signals' variation within a
    // step, O(h) in the disturbance, so the runs stay close but not equal.
    let (sc, p) = load("thm1_symmetric");
    let held = run(&p);
    let mut c = sc.clone();
    c.effects = Some(continuous());
    let q = validate(&c);
    let cont = run(&q);
    assert_ne!(format!("{held:?}"), format!("{cont:?}"));
    assert!(
        (held.v_hi - cont.v_hi).abs() < 1e-2,
        "{} {}",
        held.v_hi,
        cont.v_hi
    );
    let (th, tc) = (held.consensus_time.unwrap(), cont.consensus_time.unwrap());
    assert!((th - tc).abs() < 0.5, "{th} {tc}");
    let c = consensus_mc::conditions::evaluate(&q);
    assert!(!c.theorem && !c.proven);
    assert!(
        c.notes.iter().any(|n| n.contains("no theorem")),
        "{:?}",
        c.notes
    );
    // The manipulator scenario has constant b and tau: the continuous world is the held one
    // bit for bit.
    let (sc, p) = load("thm3_manipulator");
    let mut c = sc.clone();
    c.effects = Some(continuous());
    let (a, b) = (run(&p), run(&validate(&c)));
    assert_eq!(a.v_hi.to_bits(), b.v_hi.to_bits());
    assert_eq!(
        a.final_disagreement.to_bits(),
        b.final_disagreement.to_bits()
    );
    assert_eq!(a.consensus_time, b.consensus_time);
}

const SWEEP: &str = r#"
name = "worlds"
seed = 5
runs = 3
step = 1e-3
horizon = 3.0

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
n = 5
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
world = ["held", "continuous"]

[[variants]]
label = "tanh_sign"
reference = "tanh"
"#;

/// Columns of an Arrow file: `(f64 columns, string columns)` by name.
fn columns(path: &std::path::Path, f: &[&str], s: &[&str]) -> (Vec<Vec<f64>>, Vec<Vec<String>>) {
    use arrow_array::Array;
    use arrow_array::cast::AsArray;
    use arrow_array::types::Float64Type;
    let r =
        arrow_ipc::reader::FileReader::try_new(std::fs::File::open(path).unwrap(), None).unwrap();
    let batches: Vec<_> = r.map(|b| b.unwrap()).collect();
    let fs = f
        .iter()
        .map(|c| {
            batches
                .iter()
                .flat_map(|b| {
                    let a = b.column_by_name(c).unwrap().as_primitive::<Float64Type>();
                    (0..a.len()).map(|i| a.value(i)).collect::<Vec<_>>()
                })
                .collect()
        })
        .collect();
    let ss = s
        .iter()
        .map(|c| {
            batches
                .iter()
                .flat_map(|b| {
                    let a = b.column_by_name(c).unwrap().as_string::<i32>();
                    (0..a.len())
                        .map(|i| a.value(i).to_string())
                        .collect::<Vec<_>>()
                })
                .collect()
        })
        .collect();
    (fs, ss)
}

#[test]
fn a_world_axis_pairs_the_two_worlds_on_the_same_runs() {
    let dir = tmpdir("world-axis");
    let sweep = dir.join("worlds.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let out = dir.join("worlds.arrow");
    run_cli(&[
        "run",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    let (f, t) = columns(
        &out,
        &["initial_disagreement", "control_energy"],
        &["world"],
    );
    let world = &t[0];
    assert_eq!(world.iter().filter(|w| *w == "held").count(), 3);
    assert_eq!(world.iter().filter(|w| *w == "continuous").count(), 3);
    // Same draws (initial disagreement) in both worlds, different trajectories.
    let (d0, vhi) = (&f[0], &f[1]);
    let mut pairs = 0;
    for i in 0..world.len() {
        for j in 0..world.len() {
            if world[i] == "held" && world[j] == "continuous" && d0[i] == d0[j] {
                pairs += 1;
                assert_ne!(vhi[i], vhi[j], "rows {i} and {j}");
            }
        }
    }
    assert_eq!(pairs, 3);
    // A world that is neither names the key.
    let bad = SWEEP.replace("world = [\"held\", \"continuous\"]", "world = \"sampled\"");
    let err = consensus_mc::sweep::Sweep::parse(&bad, "w.toml".as_ref()).unwrap_err();
    assert!(err.to_string().contains("effects.world"), "{err}");
    let (sc, _) = load("thm1_symmetric");
    let text = serde_json::to_string(&sc).unwrap().replacen(
        "\"step\":",
        "\"effects\": {\"world\": \"sampled\"}, \"step\":",
        1,
    );
    let err = scenario::parse(&text, "x.json".as_ref()).unwrap_err();
    assert!(err.to_string().contains("sampled"), "{err}");
}

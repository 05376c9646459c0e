//! The Gilbert–Elliott loss channel, the noise density and the steady-state disagreement
//! (`docs/effects.md`, `disagreement_tail` in `docs/schema.md`), each against a case worked
//! from the trace:
//! - on a ring (one in-neighbour per agent, no delay, no noise) the law's reference tells
//!   whether each message arrived; the long-run loss rate of the channel is
//!   `pi_bad loss_bad + pi_good loss_good` within a tolerance for its correlated draws, its
//!   losses come in bursts (`P(lost | lost before)` well above the rate), and i.i.d. loss at
//!   the same rate does not;
//! - a sweep with the channel gives the same bytes on 1 and 2 threads, and its rows carry the
//!   model and the mean bad spell;
//! - a noise density `d` at `h = 2^-10` is the per-sample level `32 d`, bit for bit;
//! - `disagreement_tail` is the mean of `D` over the state samples `K - floor(K/10)..=K`,
//!   recomputed from the trace and the final state.

mod common;
use common::{load, run_cli, run_traced, tmpdir, validate};
use consensus_mc::fastmath::MathMode;
use consensus_mc::scenario::{
    EffectsSpec, GilbertElliottSpec, NoiseKind, NoiseScale, NoiseSpec, ParamSpec, PerAgent,
    Scenario,
};
use consensus_mc::sim::{self, Workspace};

/// `thm1_symmetric` in exact math on a directed ring (agent `i` hears `i - 1` only, so each
/// agent's reference reads one message), its gains kept as explicit parameters.
fn ring(horizon: f64, effects: EffectsSpec) -> Scenario {
    let (mut sc, p) = load("thm1_symmetric");
    sc.math = MathMode::Exact;
    sc.horizon = horizon;
    sc.controller.params = Some(ParamSpec::Explicit {
        m: p.gains.m,
        alpha: PerAgent::Each(p.gains.alpha.clone()),
        z: PerAgent::Each(p.gains.z.clone()),
        k: PerAgent::Each(p.gains.k.clone()),
        gamma: PerAgent::Each(p.gains.gamma.clone()),
    });
    let n = sc.graph.n;
    sc.graph.edges = (0..n).map(|i| ((i + n - 1) % n, i, 0.5)).collect();
    sc.effects = Some(effects);
    sc
}

/// Whether each message of the run arrived, `[k][i]`, read from the law's reference: `r_i` is
/// the one of the current neighbour position when the message arrived, the one of the held
/// position (none at all before the first arrival) when it was lost. Samples where both
/// agree are left out (`None`).
fn arrivals(sc: &Scenario) -> Vec<Vec<Option<bool>>> {
    let p = validate(sc);
    let (_, tr) = run_traced(&p);
    let (n, steps) = (p.n(), p.steps);
    let (rp, cols, w) = (p.graph.row_ptr(), p.graph.cols32(), p.graph.weights());
    let g = &p.gains;
    let x = |k: usize, i: usize| tr.x[k * n + i];
    let r_of = |i: usize, held: Option<f64>, k: usize| match held {
        Some(xj) => g.v_r - ((x(k, i) - xj) * w[rp[i]] * g.kap[i]).tanh() * g.m,
        None => g.v_r,
    };
    let mut held: Vec<Option<f64>> = vec![None; n];
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let mut row = Vec::with_capacity(n);
        for i in 0..n {
            assert_eq!(rp[i + 1] - rp[i], 1, "a ring");
            let now = x(k, cols[rp[i]] as usize);
            let r = tr.r[k * n + i];
            let (got, kept) = (r_of(i, Some(now), k), r_of(i, held[i], k));
            let fits = |a: f64| (a - r).abs() <= 1e-14;
            let arrived = match (fits(got), fits(kept)) {
                (true, false) => Some(true),
                (false, true) => Some(false),
                (true, true) => None,
                (false, false) => panic!("k = {k}, agent {i}: r = {r} fits neither"),
            };
            if arrived != Some(false) {
                held[i] = Some(now);
            }
            row.push(arrived);
        }
        out.push(row);
    }
    out
}

/// The loss rate and `P(lost at k | lost at k - 1)` over the classified samples.
fn loss_stats(a: &[Vec<Option<bool>>]) -> (f64, f64, usize) {
    let (mut seen, mut lost, mut pairs, mut both) = (0usize, 0usize, 0usize, 0usize);
    for k in 0..a.len() {
        for i in 0..a[k].len() {
            let Some(arr) = a[k][i] else { continue };
            seen += 1;
            lost += usize::from(!arr);
            if k > 0 && a[k - 1][i] == Some(false) {
                pairs += 1;
                both += usize::from(!arr);
            }
        }
    }
    (lost as f64 / seen as f64, both as f64 / pairs as f64, seen)
}

#[test]
fn the_channel_loses_at_its_long_run_rate_and_in_bursts() {
    let ge = GilbertElliottSpec {
        p_good_bad: 0.05,
        p_bad_good: 0.2,
        loss_good: 0.1,
        loss_bad: 0.8,
    };
    // pi_bad = 0.2: the long-run rate is 0.2 * 0.8 + 0.8 * 0.1 = 0.24.
    let want = ge.pi_bad() * ge.loss_bad + (1.0 - ge.pi_bad()) * ge.loss_good;
    assert!((want - 0.24).abs() < 1e-12);
    assert!((ge.mean_loss() - want).abs() < 1e-15);
    let a = arrivals(&ring(
        20.0,
        EffectsSpec {
            seed: 11,
            stream: 8,
            gilbert_elliott: Some(ge),
            ..EffectsSpec::default()
        },
    ));
    let (rate, after_loss, seen) = loss_stats(&a);
    assert!(seen > 100_000, "{seen} classified samples");
    // The draws are correlated through the state (lambda = 1 - 0.05 - 0.2 = 0.75): the
    // binomial variance times (1 + lambda) / (1 - lambda) = 7, at 4 standard errors.
    let tol = 4.0 * (want * (1.0 - want) / seen as f64 * 7.0).sqrt();
    assert!(
        (rate - want).abs() < tol,
        "loss rate {rate}, want {want} within {tol}"
    );
    // In bursts: after a loss the chain is likely still bad. P(lost | lost) = sum over the
    // states of P(state | lost) P(lost at the next sample | state) = (2/3) 0.66 + (1/3) 0.135
    // = 0.485 here, against 0.24 for i.i.d. loss.
    assert!(after_loss > 0.42, "P(lost | lost before) = {after_loss}");
    // i.i.d. loss at the same rate: P(lost | lost) is the rate itself.
    let iid = arrivals(&ring(
        20.0,
        EffectsSpec {
            seed: 11,
            stream: 8,
            p_loss: Some(want),
            ..EffectsSpec::default()
        },
    ));
    let (rate, after_loss, seen) = loss_stats(&iid);
    let tol = 4.0 * (want * (1.0 - want) / seen as f64).sqrt();
    assert!((rate - want).abs() < tol, "i.i.d. rate {rate}");
    assert!(
        (after_loss - want).abs() < 0.02,
        "i.i.d.: P(lost | lost before) = {after_loss}"
    );
}

#[test]
fn a_channel_that_never_loses_is_the_run_without_loss() {
    // loss_good = 0 and never bad (p_good_bad = 0): the channel draws but loses nothing.
    let never = ring(
        2.0,
        EffectsSpec {
            seed: 3,
            gilbert_elliott: Some(GilbertElliottSpec {
                p_good_bad: 0.0,
                p_bad_good: 0.5,
                loss_good: 0.0,
                loss_bad: 1.0,
            }),
            ..EffectsSpec::default()
        },
    );
    let none = ring(2.0, EffectsSpec::default());
    let (mut wa, mut wb) = (Workspace::new(), Workspace::new());
    let ma = sim::simulate(&validate(&never), &mut wa, None);
    let mb = sim::simulate(&validate(&none), &mut wb, None);
    assert_eq!(wa.x(), wb.x());
    assert_eq!(ma.consensus_time, mb.consensus_time);
    // And one that is always bad loses everything: no message ever arrives.
    let always = ring(
        1.0,
        EffectsSpec {
            seed: 3,
            gilbert_elliott: Some(GilbertElliottSpec {
                p_good_bad: 1.0,
                p_bad_good: 1e-9,
                loss_good: 0.0,
                loss_bad: 1.0,
            }),
            ..EffectsSpec::default()
        },
    );
    let p = validate(&always);
    let (_, tr) = run_traced(&p);
    assert!(tr.r.iter().all(|&r| r == p.gains.v_r));
}

#[test]
fn bad_channels_name_the_key() {
    for (ge, p_loss, key) in [
        (
            GilbertElliottSpec {
                p_good_bad: 0.1,
                p_bad_good: 0.0,
                loss_good: 0.0,
                loss_bad: 1.0,
            },
            None,
            "effects.gilbert_elliott.p_bad_good",
        ),
        (
            GilbertElliottSpec {
                p_good_bad: 1.5,
                p_bad_good: 0.5,
                loss_good: 0.0,
                loss_bad: 1.0,
            },
            None,
            "effects.gilbert_elliott.p_good_bad",
        ),
        (
            GilbertElliottSpec {
                p_good_bad: 0.1,
                p_bad_good: 0.5,
                loss_good: -0.1,
                loss_bad: 1.0,
            },
            None,
            "effects.gilbert_elliott.loss_good",
        ),
        (
            GilbertElliottSpec {
                p_good_bad: 0.1,
                p_bad_good: 0.5,
                loss_good: 0.0,
                loss_bad: 1.0,
            },
            Some(0.2),
            "effects.gilbert_elliott",
        ),
    ] {
        let sc = ring(
            1.0,
            EffectsSpec {
                p_loss,
                gilbert_elliott: Some(ge),
                ..EffectsSpec::default()
            },
        );
        let err = consensus_mc::scenario::validate(&sc)
            .unwrap_err()
            .to_string();
        assert!(err.contains(key), "{key}: {err}");
    }
}

const SWEEP: &str = r#"
name = "bursty_threads"
seed = 3
runs = 6
step = 1e-3
horizon = 3.0

[plant]
kind = "double_integrator"

[limits]
v_min = -1.0
v_max = 1.0
u_max = 2.0
b_min = 0.8
b_max = 1.2
tau_max = 0.3

[graph]
family = "strongly_connected"
n = { choice = [5, 7] }
p = 0.3

[uncertainty]
b = { kind = "sines" }
tau = { kind = "sines" }

[design]
alpha = 0.8
m = 0.9
z = 1.0
k = 1.0
gamma = 1.5

[initial]
x_spread = 1.0
velocity = "uniform"

[effects]
loss_model = "gilbert_elliott"
loss_burst = 50
p_loss = [0.0, 0.5, 0.9]
noise = "gaussian"
noise_scale = "density"
noise_velocity = 1e-3

[[variants]]
label = "tanh_sign"
reference = "tanh"
"#;

#[test]
fn a_sweep_with_the_channel_is_the_same_on_any_thread_count() {
    let dir = tmpdir("bursty-threads");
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
    let t = consensus_mc::store::table::Table::read(&dir.join("t1.arrow")).unwrap();
    let model = t.str("loss_model").unwrap();
    let burst = t.f64("loss_burst").unwrap();
    let p_loss = t.f64("p_loss").unwrap();
    let scale = t.str("noise_scale").unwrap();
    for i in 0..t.rows {
        assert_eq!(model[i].as_deref(), Some("gilbert_elliott"));
        assert_eq!(scale[i].as_deref(), Some("density"));
        assert!((burst[i].unwrap() - 50.0).abs() < 1e-12, "{:?}", burst[i]);
        // The row's p_loss is the channel's long-run rate, the grid's level.
        let p = p_loss[i].unwrap();
        assert!([0.0, 0.5, 0.9].iter().any(|l| (p - l).abs() < 1e-12), "{p}");
    }
    // A rate the mean bad spell cannot give is refused with the key.
    let bad = SWEEP.replace("loss_burst = 50", "loss_burst = 2");
    std::fs::write(&sweep, bad).unwrap();
    let out = common::bin()
        .args(["run", sweep.to_str().unwrap(), "--out"])
        .arg(dir.join("bad.arrow"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("effects.p_loss") && err.contains("loss_burst"),
        "{err}"
    );
}

#[test]
fn a_noise_density_is_a_level_per_sample_scaled_by_one_over_sqrt_h() {
    // h = 2^-10: 1 / sqrt(h) = 32 exactly, so the two levels are the same number.
    let noisy = |scale: NoiseScale, level: f64| {
        let mut sc = ring(
            1.0,
            EffectsSpec {
                seed: 21,
                stream: 8,
                noise_scale: scale,
                noise: Some(NoiseSpec {
                    kind: NoiseKind::Gaussian,
                    position: level,
                    velocity: level,
                    received: level,
                }),
                ..EffectsSpec::default()
            },
        );
        sc.step = 1.0 / 1024.0;
        let mut ws = Workspace::new();
        let m = sim::simulate(&validate(&sc), &mut ws, None);
        (m.final_disagreement.to_bits(), ws.x().to_vec())
    };
    let d = 1e-4;
    assert_eq!(
        noisy(NoiseScale::Density, d),
        noisy(NoiseScale::Sample, 32.0 * d)
    );
    assert_ne!(
        noisy(NoiseScale::Density, d),
        noisy(NoiseScale::Sample, d),
        "the scale is not ignored"
    );
}

#[test]
fn the_tail_disagreement_is_the_mean_of_d_over_the_last_tenth() {
    let (mut sc, _) = load("thm1_symmetric");
    sc.math = MathMode::Exact;
    sc.horizon = 1.0;
    let p = validate(&sc);
    let mut tr = consensus_mc::sim::Trace::new(usize::MAX);
    let mut ws = Workspace::new();
    let m = sim::simulate(&p, &mut ws, Some(&mut tr));
    let (n, steps) = (p.n(), p.steps);
    assert_eq!(steps, 1000);
    let d = |xs: &[f64]| {
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - xs.iter().copied().fold(f64::INFINITY, f64::min)
    };
    // State samples 900..=1000: 900..=999 from the trace, 1000 the final state.
    let mut sum = 0.0;
    for k in 900..steps {
        sum += d(&tr.x[k * n..(k + 1) * n]);
    }
    sum += d(ws.x());
    let want = sum / 101.0;
    let got = m.disagreement_tail.expect("a run to the horizon");
    assert!(
        (got - want).abs() <= 1e-15 * want.abs().max(1e-300),
        "{got} vs {want}"
    );
    // Not the final disagreement alone, nor the whole run's mean: the check can tell.
    let all: f64 = (0..steps)
        .map(|k| d(&tr.x[k * n..(k + 1) * n]))
        .sum::<f64>()
        / steps as f64;
    assert!(
        (got - all).abs() > 1e-6 * want,
        "{got} vs the run's mean {all}"
    );
    assert!((got - m.final_disagreement).abs() > 0.0);
}

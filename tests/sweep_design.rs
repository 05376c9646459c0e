//! Sweep design: absolute gains (`[gains]`, per run or per agent, shared or per variant),
//! grid axes inside variants with label templates, the covariate columns, and the errors of
//! bad input (both forms for one parameter, gains the law cannot use, a grid inside a
//! distribution, bad templates).

use std::path::Path;

use arrow_array::Array;
use consensus_mc::error::InputError;
use consensus_mc::mc::run::rows_of_run;
use consensus_mc::scenario::{ParamSpec, PerAgent};
use consensus_mc::sim::Workspace;
use consensus_mc::store::row::Row;
use consensus_mc::sweep::Sweep;
use consensus_mc::sweep::sample::{self, Stream};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A small sweep: `{gains}` and `{design}` go into their tables, `{variants}` after.
fn sweep_text(design: &str, gains: &str, variants: &str) -> String {
    format!(
        r#"name = "design_test"
seed = 5
runs = 4
step = 1e-3
horizon = 2.0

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
family = "erdos_renyi"
n = 6
p = {{ uniform = [0.3, 0.6] }}

[uncertainty]
b = {{ kind = {{ choice = ["constant", "sines", "switching", "adversarial"] }} }}
tau = {{ kind = {{ choice = ["constant", "sines", "adversarial"] }} }}

[design]
{design}

[gains]
{gains}

[initial]
x_spread = 2.0
velocity = "uniform"

{variants}
"#
    )
}

const TANH: &str = "[[variants]]\nlabel = \"tanh\"\nreference = \"tanh\"\n";

fn parse(text: &str) -> Result<Sweep, InputError> {
    Sweep::parse(text, Path::new("design_test.toml"))
}

fn ok(text: &str) -> Sweep {
    parse(text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The error message, which must name the file.
fn err(text: &str) -> String {
    let e = parse(text)
        .err()
        .unwrap_or_else(|| panic!("accepted:\n{text}"));
    let m = e.to_string();
    assert!(m.contains("design_test.toml"), "names the file: {m}");
    m
}

fn assert_err(text: &str, needles: &[&str]) {
    let m = err(text);
    for n in needles {
        assert!(m.contains(n), "expected `{n}` in: {m}");
    }
}

fn rows(s: &Sweep) -> Vec<Row> {
    let mut ws = Workspace::new();
    (0..s.total_runs())
        .flat_map(|r| rows_of_run(s, r, &mut ws))
        .collect()
}

fn params(r: &Row) -> consensus_mc::store::row::Params {
    r.params
        .unwrap_or_else(|| panic!("{:?}: {:?}", r.outcome, r.message))
}

#[test]
fn fixed_k_in_gains_is_the_same_in_every_row() {
    let s = ok(&sweep_text(
        "alpha = 0.5",
        "k = 0.5",
        &format!("{TANH}[[variants]]\nlabel = \"rho\"\nreference = \"rho\"\n"),
    ));
    assert!(s.variants.iter().all(|v| v.absolute.k && !v.absolute.alpha));
    let rows = rows(&s);
    assert_eq!(rows.len(), 8);
    for r in &rows {
        let p = params(r);
        assert_eq!((p.k_min, p.k_max), (0.5, 0.5), "run {}", r.run);
        // alpha still placed from its fraction: halfway between tau_max/b_min and u_max.
        let a = 0.375 + 0.5 * (2.0 - 0.375);
        assert!((p.alpha_min - a).abs() < 1e-12 && p.alpha_max == p.alpha_min);
        assert!(r.conditions.is_some(), "conditions evaluated");
    }
    // The scenario writes every parameter out; without [gains] it keeps the fractions.
    let drawn = sample::draw(&s, 0).unwrap();
    let (sc, _) = sample::variant_scenario(&s, &drawn, 0);
    match sc.controller.params {
        Some(ParamSpec::Explicit {
            k: PerAgent::Each(k),
            ..
        }) => {
            assert!(k.iter().all(|&x| x == 0.5))
        }
        other => panic!("{other:?}"),
    }
    let plain = ok(&sweep_text("k = 0.5", "", TANH));
    let drawn = sample::draw(&plain, 0).unwrap();
    let (sc, _) = sample::variant_scenario(&plain, &drawn, 0);
    assert!(matches!(sc.controller.params, Some(ParamSpec::Design(_))));
}

#[test]
fn gains_per_run_and_per_agent() {
    let per_run = ok(&sweep_text("", "k = { uniform = [0.1, 0.6] }", TANH));
    let per_agent = ok(&sweep_text(
        "",
        "k = { uniform = [0.1, 0.6], per = \"agent\" }\nz = { choice = [0.05, 0.1], per = \"run\" }",
        TANH,
    ));
    let (a, b) = (rows(&per_run), rows(&per_agent));
    for r in &a {
        let p = params(r);
        assert_eq!(p.k_min, p.k_max, "per run: every agent the same");
        assert!((0.1..0.6).contains(&p.k_min));
    }
    let mut spread = 0;
    for r in &b {
        let p = params(r);
        assert!((0.1..0.6).contains(&p.k_min) && (0.1..0.6).contains(&p.k_max));
        spread += (p.k_min < p.k_max) as usize;
        assert!(p.z_min == p.z_max && [0.05, 0.1].contains(&p.z_min));
        assert!(r.fractions.is_some() && r.absolute.k && r.absolute.z);
    }
    assert_eq!(
        spread,
        b.len(),
        "per agent: six agents never all draw the same k"
    );
    // Gamma drawn per agent: the gamma column's min and max differ.
    let g = ok(&sweep_text(
        "",
        "gamma = { uniform = [1.2, 1.8], per = \"agent\" }",
        TANH,
    ));
    for r in rows(&g) {
        let p = params(&r);
        assert!(1.2 <= p.gamma_min && p.gamma_min < p.gamma_max && p.gamma_max < 1.8);
    }
}

#[test]
fn variant_gains_override_the_shared_form() {
    let s = ok(&sweep_text(
        "k = 0.5",
        "",
        &format!(
            "{TANH}[[variants]]\nlabel = \"tanh_k03\"\nreference = \"tanh\"\ngains = {{ k = 0.3 }}\n"
        ),
    ));
    assert!(!s.variants[0].absolute.k && s.variants[1].absolute.k);
    let rows = rows(&s);
    for pair in rows.chunks(2) {
        assert_eq!(params(&pair[1]).k_max, 0.3);
        // The shared fraction on the other: k = 0.5 of each agent's bound, not 0.3.
        assert!(params(&pair[0]).k_max != 0.3);
        assert_eq!(pair[0].fractions.unwrap().k, 0.5);
    }
    // And a fraction override on top of shared absolute gains.
    let s = ok(&sweep_text(
        "",
        "k = 0.4",
        &format!(
            "{TANH}[[variants]]\nlabel = \"tanh_frac\"\nreference = \"tanh\"\ndesign = {{ k = 0.5 }}\n"
        ),
    ));
    assert!(s.variants[0].absolute.k && !s.variants[1].absolute.k);
}

#[test]
fn both_forms_for_one_parameter_are_refused() {
    assert_err(
        &sweep_text("k = 0.8", "k = 0.5", TANH),
        &["gains.k", "`design.k` and `gains.k` both set k", ":"],
    );
    assert_err(
        &sweep_text(
            "",
            "",
            "[[variants]]\nlabel = \"x\"\nreference = \"tanh\"\ndesign = { alpha = 0.5 }\ngains = { alpha = 1.0 }\n",
        ),
        &[
            "variants[0].gains.alpha",
            "`variants[0].design.alpha` and `variants[0].gains.alpha`",
        ],
    );
}

#[test]
fn gains_the_law_cannot_use_are_refused() {
    for (gains, needles) in [
        ("alpha = 2.5", &["gains.alpha", "above u_max = 2"][..]),
        (
            "alpha = { uniform = [1.0, 2.2] }",
            &["gains.alpha", "alpha can reach 2.2"],
        ),
        (
            "alpha = 0.3\nk = 0.5",
            &["gains.alpha", "never above tau_max / b_min"],
        ),
        ("k = 0.0", &["gains.k", "must be > 0"]),
        ("k = { uniform = [-0.1, 0.5] }", &["gains.k", "can be -0.1"]),
        ("gamma = -1.0", &["gains.gamma", "theorems need gamma > 1"]),
        ("z = 0", &["gains.z", "must be > 0"]),
        ("m = 1.0", &["gains.m", "z as a fraction"]),
        (
            "m = { uniform = [0.2, 0.5], per = \"agent\" }",
            &["gains.m", "common to all agents"],
        ),
        (
            "k = { uniform = [0.1, 0.5], per = \"agents\" }",
            &["gains.k", "`per` takes"],
        ),
        (
            "k = { per = \"agent\" }",
            &["gains.k", "goes with a distribution"],
        ),
        (
            "k = { uniform = [0.1, 0.5], per = \"agent\", choice = [1] }",
            &["gains.k", "exactly one of"],
        ),
        ("kappa = 1.0", &["unknown field `kappa`"]),
    ] {
        assert_err(&sweep_text("", gains, TANH), needles);
    }
    // m above its bound is usable when z is given too (outside the conditions: recorded).
    let s = ok(&sweep_text("", "m = 1.2\nz = 0.05", TANH));
    for r in rows(&s) {
        assert_eq!(params(&r).m, 1.2);
        assert_eq!(r.conditions.as_ref().unwrap().all_hold, Some(false));
    }
    // alpha above tau_max/b_min in some runs only: k as a fraction cannot be placed in all
    // of them; with k absolute it can, and the rows record the conditions.
    let tau = |t: &str| t.replace("tau_max = 0.3", "tau_max = [0.1, 0.35]");
    assert_err(
        &tau(&sweep_text("", "alpha = 0.4", TANH)),
        &["gains.alpha", "give k as an absolute value too"],
    );
    let s = ok(&tau(&sweep_text("", "alpha = 0.4\nk = 0.2", TANH)));
    let holds: Vec<Option<bool>> = rows(&s)
        .iter()
        .map(|r| r.conditions.as_ref().unwrap().all_hold)
        .collect();
    // tau_max = 0.1: 0.1/0.8 < 0.4 (k may hold); tau_max = 0.35: 0.4375 > 0.4, fails.
    assert!(holds[4..].iter().all(|h| *h == Some(false)), "{holds:?}");
    // The line of the offending key is given.
    let text = sweep_text("", "alpha = 2.5", TANH);
    let line = text.lines().position(|l| l == "alpha = 2.5").unwrap() + 1;
    assert!(err(&text).contains(&format!(":{line}")), "{}", err(&text));
}

#[test]
fn a_grid_inside_a_distribution_is_refused() {
    for g in [
        "k = { uniform = [[0.1, 0.2], 0.5] }",
        "k = { choice = [[0.1, 0.2]] }",
        "k = { normal = { mean = [0.3, 0.4], sd = 0.1, lo = 0.1, hi = 0.6 } }",
    ] {
        assert_err(
            &sweep_text("", g, TANH),
            &[
                "gains.k",
                "a grid axis (a list) cannot sit inside a distribution",
            ],
        );
    }
    assert_err(
        &sweep_text("k = { uniform = [[0.1, 0.2], 0.5] }", "", TANH),
        &["design.k", "inside a distribution"],
    );
}

const BL: &str = "[[variants]]\nlabel = \"tanh_boundary_layer\"\nreference = \"tanh\"\nswitching = { kind = \"boundary_layer\", phi = [0.01, 0.1] }\n";

#[test]
fn a_list_inside_a_variant_expands_it() {
    let s = ok(&sweep_text("", "", BL));
    let labels: Vec<&str> = s.variants.iter().map(|v| v.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "tanh_boundary_layer[phi=0.01]",
            "tanh_boundary_layer[phi=0.1]"
        ]
    );
    assert!(s.variants.iter().all(|v| v.base == "tanh_boundary_layer"));
    // Runs are not multiplied: one grid point, the variants run on the same scenarios.
    assert_eq!(s.total_runs(), 4);
    let rows = rows(&s);
    assert_eq!(rows.len(), 8);
    for pair in rows.chunks(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert_eq!(a.run, b.run);
        assert_eq!((a.switching_phi, b.switching_phi), (Some(0.01), Some(0.1)));
        assert_eq!(a.variant_base, "tanh_boundary_layer");
        let (ca, cb) = (a.covariates.unwrap(), b.covariates.unwrap());
        assert_eq!(ca.initial_disagreement, cb.initial_disagreement);
        assert_eq!(ca.b_counts, cb.b_counts);
        assert_eq!(
            a.graph.as_ref().unwrap().edges,
            b.graph.as_ref().unwrap().edges
        );
    }
    // A template.
    let t = ok(&sweep_text(
        "",
        "",
        &BL.replace("\"tanh_boundary_layer\"", "\"bl_{phi}\""),
    ));
    let labels: Vec<&str> = t.variants.iter().map(|v| v.label.as_str()).collect();
    assert_eq!(labels, ["bl_0.01", "bl_0.1"]);
    let t = ok(&sweep_text(
        "",
        "",
        &BL.replace("\"tanh_boundary_layer\"", "\"bl_{switching.phi}\""),
    ));
    assert_eq!(t.variants[1].label, "bl_0.1");
}

#[test]
fn several_lists_give_the_product_and_keep_common_random_numbers() {
    // A baseline's two gains: 2 x 2 variants, first axis (k_d, alphabetical) slowest.
    let pd = "[[variants]]\nlabel = \"pd\"\nlaw = { kind = \"saturated_pd\", k_p = [1, 2], k_d = [1.5, 3] }\n";
    let s = ok(&sweep_text("", "", pd));
    let labels: Vec<&str> = s.variants.iter().map(|v| v.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "pd[k_d=1.5,k_p=1]",
            "pd[k_d=1.5,k_p=2]",
            "pd[k_d=3,k_p=1]",
            "pd[k_d=3,k_p=2]"
        ]
    );
    assert_eq!(
        s.variants[2].law,
        consensus_mc::scenario::LawSpec::SaturatedPd { k_p: 1.0, k_d: 3.0 }
    );
    // A list of fixed gains beside a distribution of the variant's own: every expanded
    // variant draws the same values (its stream is keyed by the label as written).
    let v = "[[variants]]\nlabel = \"t_{k}\"\nreference = \"tanh\"\ngains = { k = [0.2, 0.4], alpha = { uniform = [0.5, 1.5] } }\n";
    let s = ok(&sweep_text("", "", v));
    assert_eq!(s.variants.len(), 2);
    for pair in rows(&s).chunks(2) {
        let (a, b) = (params(&pair[0]), params(&pair[1]));
        assert_eq!((a.k_max, b.k_max), (0.2, 0.4));
        assert_eq!(
            a.alpha_min, b.alpha_min,
            "same own draws in run {}",
            pair[0].run
        );
        assert!((0.5..1.5).contains(&a.alpha_min));
    }
    // A design override as a list.
    let v = "[[variants]]\nlabel = \"t\"\nreference = \"rho\"\ndesign = { k = [0.3, 0.6] }\n";
    let s = ok(&sweep_text("", "", v));
    assert_eq!(s.variants[1].label, "t[k=0.6]");
    for pair in rows(&s).chunks(2) {
        assert_eq!(pair[0].fractions.unwrap().k, 0.3);
        assert_eq!(pair[1].fractions.unwrap().k, 0.6);
    }
}

#[test]
fn bad_variant_grids_and_templates_are_refused() {
    let two = "[[variants]]\nlabel = \"pd_{k_p}\"\nlaw = { kind = \"saturated_pd\", k_p = [1, 2], k_d = [1, 3] }\n";
    assert_err(
        &sweep_text("", "", two),
        &["variants[0].label", "does not name the list k_d"],
    );
    let none = "[[variants]]\nlabel = \"x_{phi}\"\nreference = \"tanh\"\n";
    assert_err(
        &sweep_text("", "", none),
        &["variants[0].label", "{phi}", "not a list"],
    );
    let clash = format!(
        "{BL}[[variants]]\nlabel = \"tanh_boundary_layer[phi=0.1]\"\nreference = \"tanh\"\n"
    );
    assert_err(
        &sweep_text("", "", &clash),
        &["tanh_boundary_layer[phi=0.1]", "unique"],
    );
    assert_err(
        &sweep_text("", "", &BL.replace("[0.01, 0.1]", "[0.01, -0.1]")),
        &["switching.phi", "must be finite, > 0"],
    );
    assert_err(
        &sweep_text("", "", &BL.replace("[0.01, 0.1]", "[]")),
        &["variants[0].switching.phi", "empty list"],
    );
    assert_err(
        &sweep_text("", "", &BL.replace("[0.01, 0.1]", "[0.01, \"wide\"]")),
        &["variants[0].switching.phi", "finite numbers"],
    );
    assert_err(
        &sweep_text(
            "",
            "",
            "[[variants]]\nlabel = \"pd\"\nlaw = { kind = \"saturated_pd\", k_p = [1, 2] }\ngains = { k = 0.3 }\n",
        ),
        &["variants[0]", "no reference, switching, design or gains"],
    );
    assert_err(
        &sweep_text(
            "",
            "",
            "[[variants]]\nlabel = \"x\"\nlaw = { kind = \"fancy\" }\n",
        ),
        &["variants[0].law", "fancy"],
    );
}

#[test]
fn covariates_and_the_run_seed() {
    let s = ok(&sweep_text("", "k = 0.4", TANH));
    let mut ws = Workspace::new();
    for run in 0..s.total_runs() {
        let r = &rows_of_run(&s, run, &mut ws)[0];
        let drawn = sample::draw(&s, run).unwrap();
        let c = r.covariates.unwrap();
        let n = drawn.graph.n() as u64;
        assert_eq!(c.b_counts.iter().sum::<u64>(), n);
        assert_eq!(c.tau_counts.iter().sum::<u64>(), n);
        assert_eq!(c.tau_counts[2], 0, "tau never switches in this sweep");
        let x = &drawn.base.initial.x;
        let d0 =
            x.iter().cloned().fold(f64::MIN, f64::max) - x.iter().cloned().fold(f64::MAX, f64::min);
        assert_eq!(c.initial_disagreement, d0);
        let p = c.graph_p.unwrap();
        assert!((0.3..0.6).contains(&p) && c.graph_extra.is_none());
        assert_eq!(
            (r.seed, r.stream_base, r.horizon),
            (5, 64 * run as u64, 2.0)
        );
        // The initial positions re-drawn outside the engine from the row's seed and
        // stream_base: stream 5, x_i uniform in [-x_spread, x_spread] (x_spread fixed).
        let mut rng = ChaCha8Rng::seed_from_u64(r.seed);
        rng.set_stream(r.stream_base + Stream::Initial as u64);
        let again: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..=2.0)).collect();
        assert_eq!(&again, x, "run {run}");
    }
    // The columns as written: edge density, graph_extra null when p is given, kind counts.
    let rows: Vec<Row> = (0..s.total_runs())
        .flat_map(|r| rows_of_run(&s, r, &mut ws))
        .collect();
    let schema = std::sync::Arc::new(consensus_mc::store::row::schema(false));
    let b = consensus_mc::store::row::batch(&rows, schema).unwrap();
    let f64s = |c: &str| {
        b.column_by_name(c)
            .unwrap()
            .as_any()
            .downcast_ref::<arrow_array::Float64Array>()
            .unwrap()
            .clone()
    };
    let u64s = |c: &str| {
        b.column_by_name(c)
            .unwrap()
            .as_any()
            .downcast_ref::<arrow_array::UInt64Array>()
            .unwrap()
            .clone()
    };
    let (density, edges, n) = (f64s("edge_density"), u64s("edges"), u64s("n"));
    let (extra, adv_tau, z_max) = (
        u64s("graph_extra"),
        u64s("n_adversarial_tau"),
        f64s("z_max"),
    );
    let frac_k = f64s("frac_k");
    for (i, r) in rows.iter().enumerate() {
        let nn = n.value(i) as f64;
        assert_eq!(density.value(i), edges.value(i) as f64 / (nn * (nn - 1.0)));
        assert!(extra.is_null(i));
        assert_eq!(adv_tau.value(i), r.covariates.unwrap().tau_counts[3]);
        assert_eq!(z_max.value(i), params(r).z_max);
        assert!(frac_k.is_null(i), "k is absolute: no fraction");
        assert!(f64s("frac_alpha").is_valid(i), "alpha is still a fraction");
    }
}

/// A valid sweep never makes an invalid scenario of its own draws: for every uncertainty
/// kind, at bounds drawn at random (including the audit's `b` in [1.0, 1.2], [0.8, 1.5],
/// [0.8, 2], [0.5, 1.8], where `mid ± half` landed one ulp outside and every row came back
/// `invalid_scenario`), every drawn scenario validates.
#[test]
fn a_valid_sweep_draws_only_valid_scenarios_at_any_bounds() {
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let mut bounds: Vec<(f64, f64, f64)> = vec![
        (1.0, 1.2, 0.3),
        (0.8, 1.5, 0.3),
        (0.8, 2.0, 0.3),
        (0.5, 1.8, 0.3),
    ];
    for _ in 0..60 {
        let b_min: f64 = rng.random_range(0.05..3.0);
        let b_max = b_min + rng.random_range(0.0..3.0);
        // Assumption 1: tau_max < b_min u_max (u_max = 2).
        let tau_max = rng.random_range(0.0..1.9 * b_min);
        bounds.push((b_min, b_max, tau_max));
    }
    let kinds = ["constant", "sines", "switching", "adversarial"];
    let mut checked = 0;
    for (b_min, b_max, tau_max) in bounds {
        for b_kind in &kinds[..3] {
            for tau_kind in kinds {
                let text = format!(
                    r#"name = "bounds"
seed = 3
runs = 3
step = 1e-3
horizon = 1.0

[plant]
kind = "double_integrator"

[limits]
v_min = -1.0
v_max = 1.0
u_max = 2.0
b_min = {b_min:?}
b_max = {b_max:?}
tau_max = {tau_max:?}

[graph]
family = "strongly_connected"
n = 4

[uncertainty]
b = {{ kind = "{b_kind}" }}
tau = {{ kind = "{tau_kind}" }}

[initial]
x_spread = 1.0
velocity = "uniform"

[[variants]]
label = "tanh"
reference = "tanh"
"#
                );
                let s = Sweep::parse(&text, Path::new("bounds.toml"))
                    .unwrap_or_else(|e| panic!("{b_kind}/{tau_kind} at {b_min}, {b_max}: {e}"));
                for run in 0..s.total_runs() {
                    let sc = s.scenario_of(run, None).unwrap();
                    if let Err(e) = consensus_mc::scenario::validate(&sc) {
                        panic!(
                            "b {b_kind} in [{b_min:?}, {b_max:?}], tau {tau_kind} up to \
                             {tau_max:?}, run {run}: {e}"
                        );
                    }
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 64 * 3 * 4 * 3);
}

/// Issue 29.8: expanding a variant's list was quadratic (each grid point copied the whole
/// list): 20,000 `phi` values took 7.6 s, 200,000 more than 20 s. Now the list is read once
/// per point without a copy (0.13 s and 1.1 s through `validate`, docs/reliability.md). Here
/// 100,000 values expand into as many variants, each with its own value; were the expansion
/// quadratic again this test would take minutes, not a second.
#[test]
fn a_long_variant_list_expands_into_one_variant_per_value() {
    let n = 100_000;
    let phis: Vec<String> = (0..n)
        .map(|k| format!("{:.9}", 0.001 + k as f64 * 1e-8))
        .collect();
    let text = sweep_text(
        "",
        "",
        &format!(
            "[[variants]]\nlabel = \"bl\"\nreference = \"tanh\"\nswitching = {{ kind = \"boundary_layer\", phi = [{}] }}\n",
            phis.join(", ")
        ),
    );
    let s = Sweep::parse(&text, Path::new("long.toml")).unwrap();
    assert_eq!(s.variants.len(), n);
    for k in [0, 1, n / 2, n - 1] {
        let v = &s.variants[k];
        assert_eq!(
            v.point,
            vec![("switching.phi".to_string(), phis[k].parse().unwrap())]
        );
        assert_eq!(
            v.label,
            format!("bl[phi={}]", phis[k].parse::<f64>().unwrap())
        );
    }
}

/// A value of `graph.n` that a choice names is drawn as it is: one that cannot hold the
/// family's extra edges, or is below the family's size, is refused at load (every run that drew
/// it would be an invalid scenario), not only the largest value.
#[test]
fn every_named_value_of_n_must_fit_the_family() {
    let base = sweep_text(
        "alpha = 0.5\nm = 0.5\nz = 1.0\nk = 0.5\ngamma = 1.5",
        "",
        TANH,
    )
    .replace(
        "family = \"erdos_renyi\"\nn = 6\np = { uniform = [0.3, 0.6] }",
        "family = \"strongly_connected\"\nn = { choice = [5, 2, 7] }\nextra = 3",
    );
    assert_err(
        &base,
        &[
            "graph.extra",
            "strongly_connected with n = 2 has room for 0 extra edges, extra asks for 3",
        ],
    );
    // Without the 2, every value fits.
    ok(&base.replace("[5, 2, 7]", "[5, 6, 7]"));
    // A value below the family's size.
    assert_err(
        &base
            .replace(
                "family = \"strongly_connected\"",
                "family = \"directed_ring\"",
            )
            .replace("extra = 3\n", "")
            .replace("[5, 2, 7]", "[5, 1, 7]"),
        &["graph.n", "directed_ring needs n >= 2, and n can be 1"],
    );
}

//! Structured fuzzing of both parsers: the shipped sweeps (TOML) and scenarios (JSON) with
//! one to three mutations each (a value replaced by a value of another kind or range, a key
//! removed or added, a list emptied, a table made a scalar), drawn from a fixed seed
//! (ChaCha8), so every run of the test sees the same cases.
//!
//! In process, 12,000 sweep and 12,000 scenario cases, the replacement values including
//! extreme finite ones (±1e308, 1.7e308, 2^64, subnormals): parsing never panics, and an
//! invalid input gives an error that names the file and a key path or a line; of the first
//! 4,000 sweep cases, each one accepted has its first two runs drawn, validated and simulated
//! (500 steps): no `invalid_scenario`, `panicked` or `non_finite` run that its own checks
//! could have refused. Through the command
//! line, 150 invalid sweeps (`run`) and 150 invalid scenarios (`simulate`): exit 2, the file
//! named, and no output file (nor partial, lock or temporary) left behind.

mod common;
use common::{bin, tmpdir};

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use consensus_mc::error::InputError;
use consensus_mc::scenario;
use consensus_mc::sweep::Sweep;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const IN_PROCESS: usize = 12_000;
const THROUGH_CLI: usize = 150;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shipped(dir: &str, ext: &str) -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(root().join(dir)).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == ext) {
            out.push((p.clone(), std::fs::read_to_string(&p).unwrap()));
        }
    }
    out.sort();
    out
}

/// A generic tree of values, so one mutator serves TOML and JSON.
#[derive(Clone, Debug)]
enum Tree {
    Num(f64),
    Int(i64),
    Str(String),
    Bool(bool),
    List(Vec<Tree>),
    Table(Vec<(String, Tree)>),
}

fn from_toml(v: &toml::Value) -> Tree {
    match v {
        toml::Value::Float(x) => Tree::Num(*x),
        toml::Value::Integer(i) => Tree::Int(*i),
        toml::Value::String(s) => Tree::Str(s.clone()),
        toml::Value::Boolean(b) => Tree::Bool(*b),
        toml::Value::Array(a) => Tree::List(a.iter().map(from_toml).collect()),
        toml::Value::Table(t) => {
            Tree::Table(t.iter().map(|(k, v)| (k.clone(), from_toml(v))).collect())
        }
        toml::Value::Datetime(d) => Tree::Str(d.to_string()),
    }
}

fn to_toml(t: &Tree) -> toml::Value {
    match t {
        Tree::Num(x) => toml::Value::Float(*x),
        Tree::Int(i) => toml::Value::Integer(*i),
        Tree::Str(s) => toml::Value::String(s.clone()),
        Tree::Bool(b) => toml::Value::Boolean(*b),
        Tree::List(a) => toml::Value::Array(a.iter().map(to_toml).collect()),
        Tree::Table(t) => {
            toml::Value::Table(t.iter().map(|(k, v)| (k.clone(), to_toml(v))).collect())
        }
    }
}

fn from_json(v: &serde_json::Value) -> Tree {
    match v {
        serde_json::Value::Number(n) => match n.as_i64() {
            Some(i) => Tree::Int(i),
            None => Tree::Num(n.as_f64().unwrap()),
        },
        serde_json::Value::String(s) => Tree::Str(s.clone()),
        serde_json::Value::Bool(b) => Tree::Bool(*b),
        serde_json::Value::Null => Tree::Str("null".into()),
        serde_json::Value::Array(a) => Tree::List(a.iter().map(from_json).collect()),
        serde_json::Value::Object(o) => {
            Tree::Table(o.iter().map(|(k, v)| (k.clone(), from_json(v))).collect())
        }
    }
}

fn to_json(t: &Tree) -> serde_json::Value {
    match t {
        // JSON has no non-finite numbers: such a mutation becomes a string.
        Tree::Num(x) => serde_json::Number::from_f64(*x)
            .map(serde_json::Value::Number)
            .unwrap_or_else(|| serde_json::Value::String(format!("{x}"))),
        Tree::Int(i) => serde_json::Value::from(*i),
        Tree::Str(s) => serde_json::Value::String(s.clone()),
        Tree::Bool(b) => serde_json::Value::Bool(*b),
        Tree::List(a) => serde_json::Value::Array(a.iter().map(to_json).collect()),
        Tree::Table(t) => {
            serde_json::Value::Object(t.iter().map(|(k, v)| (k.clone(), to_json(v))).collect())
        }
    }
}

/// Every path to a node (indices into tables and lists).
fn paths(t: &Tree, at: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
    out.push(at.clone());
    match t {
        Tree::List(a) => {
            for (i, c) in a.iter().enumerate() {
                at.push(i);
                paths(c, at, out);
                at.pop();
            }
        }
        Tree::Table(m) => {
            for (i, (_, c)) in m.iter().enumerate() {
                at.push(i);
                paths(c, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

fn node<'a>(t: &'a mut Tree, path: &[usize]) -> &'a mut Tree {
    match path.split_first() {
        None => t,
        Some((&i, rest)) => match t {
            Tree::List(a) => node(&mut a[i], rest),
            Tree::Table(m) => node(&mut m[i].1, rest),
            _ => unreachable!(),
        },
    }
}

/// A replacement value: out-of-range numbers, wrong kinds, malformed distributions.
fn value(rng: &mut ChaCha8Rng) -> Tree {
    let nums = [
        0.0,
        -1.0,
        1.0,
        2.0,
        0.5,
        -0.5,
        1e-12,
        1e12,
        1e300,
        -1e300,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        7.0,
        1.5,
        3.0,
        // Extreme finite values (issue 29): near the largest double, 2^64, subnormals.
        1e308,
        -1e308,
        1.7e308,
        18446744073709551616.0,
        5e-324,
        -5e-324,
        2.2e-308,
    ];
    match rng.random_range(0..12) {
        0..=3 => Tree::Num(nums[rng.random_range(0..nums.len())]),
        4 => Tree::Int([0i64, -1, 1, 2, 1 << 40, i64::MAX, i64::MIN][rng.random_range(0..7)]),
        5 => Tree::Str(
            [
                "",
                "x",
                "uniform",
                "sines",
                "tanh",
                "circulant",
                "paper7",
                "spanning_tree",
            ][rng.random_range(0..8)]
            .into(),
        ),
        6 => Tree::Bool(rng.random_bool(0.5)),
        7 => Tree::List(vec![]),
        8 => Tree::List(
            (0..rng.random_range(1..4))
                .map(|_| Tree::Num(nums[rng.random_range(0..nums.len())]))
                .collect(),
        ),
        9 => {
            let name =
                ["uniform", "log_uniform", "choice", "normal", "gaussian"][rng.random_range(0..5)];
            let inner = match rng.random_range(0..3) {
                0 => Tree::List(vec![Tree::Num(1.0), Tree::Num(0.0)]),
                1 => Tree::List(vec![Tree::Num(-1.0), Tree::Num(2.0), Tree::Num(3.0)]),
                _ => Tree::Table(vec![
                    ("mean".into(), Tree::Num(0.0)),
                    ("sd".into(), Tree::Num(-1.0)),
                ]),
            };
            Tree::Table(vec![(name.into(), inner)])
        }
        10 => Tree::Table(vec![]),
        _ => Tree::Table(vec![("kind".into(), Tree::Str("nonsense".into()))]),
    }
}

/// Applies one to three mutations.
fn mutate(t: &mut Tree, rng: &mut ChaCha8Rng) {
    for _ in 0..rng.random_range(1..=3) {
        let mut all = Vec::new();
        paths(t, &mut Vec::new(), &mut all);
        let p = all[rng.random_range(0..all.len())].clone();
        match rng.random_range(0..10) {
            // Remove a key or element.
            0 | 1 if !p.is_empty() => {
                let (last, parent) = p.split_last().unwrap();
                match node(t, parent) {
                    Tree::List(a) => {
                        a.remove(*last);
                    }
                    Tree::Table(m) => {
                        m.remove(*last);
                    }
                    _ => {}
                }
            }
            // Add an unknown key.
            2 => {
                if let Tree::Table(m) = node(t, &p) {
                    m.push(("unknown_key".into(), value(rng)));
                }
            }
            // Replace a value.
            _ => *node(t, &p) = value(rng),
        }
    }
}

/// An error is acceptable when it names the file and where in it: a key path or a line.
fn located(e: &InputError, file: &str) -> bool {
    let msg = e.to_string();
    if !msg.contains(file) {
        return false;
    }
    match e {
        InputError::Spec { key, line, .. } => !key.is_empty() || line.is_some(),
        InputError::Parse { line, .. } => *line > 0,
        InputError::Invalid { field, .. } => !field.is_empty(),
        _ => false,
    }
}

/// The mutated sweeps: `(text, Ok(()) or the error)`.
fn sweep_cases(n: usize) -> Vec<(String, Result<(), String>)> {
    let bases = shipped("sweeps", "toml");
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let (_, text) = &bases[i % bases.len()];
        let mut t = from_toml(&toml::Value::Table(toml::from_str(text).unwrap()));
        mutate(&mut t, &mut rng);
        let mutated = match toml::to_string(&to_toml(&t)) {
            Ok(s) => s,
            // A mutation TOML cannot write (a list of mixed tables): cut the text instead.
            Err(_) => {
                // At a character boundary (the shipped sweeps hold non-ASCII comments).
                let mut k = rng.random_range(0..text.len());
                while !text.is_char_boundary(k) {
                    k -= 1;
                }
                text[..k].to_string()
            }
        };
        let file = Path::new("fuzz.toml");
        let res = catch_unwind(AssertUnwindSafe(|| Sweep::parse(&mutated, file)));
        let res = match res {
            Err(_) => panic!("case {i}: Sweep::parse panicked on:\n{mutated}"),
            Ok(Ok(s)) => {
                // A valid sweep: its estimate must not panic either.
                let e = consensus_mc::mc::engine::estimate(&s);
                assert!(e.runs >= 1, "case {i}");
                if i < DRAWN {
                    accepted_sweep_draws_valid_runs(i, &s, &mutated);
                }
                Ok(())
            }
            Ok(Err(e)) => {
                assert!(
                    located(&e, "fuzz.toml"),
                    "case {i}: `{e}` names no key path or line:\n{mutated}"
                );
                Err(e.to_string())
            }
        };
        out.push((mutated, res));
    }
    out
}

/// How many of the mutated sweeps, when accepted, also have their first two runs drawn and
/// checked ([`accepted_sweep_draws_valid_runs`]).
const DRAWN: usize = 4_000;

/// The accepted sweeps whose runs were drawn.
static DRAWN_RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// An accepted sweep's first two runs: every variant's scenario is drawn and validates (no
/// `invalid_scenario` row its own checks could have refused at load), and simulated over at
/// most 500 steps, it is neither non-finite nor a panic.
fn accepted_sweep_draws_valid_runs(i: usize, s: &Sweep, text: &str) {
    DRAWN_RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let labels: Vec<String> = s.variants.iter().map(|v| v.label.clone()).collect();
    for run in 0..s.total_runs().min(2) {
        for label in &labels {
            let drawn = catch_unwind(AssertUnwindSafe(|| s.scenario_of(run, Some(label))));
            let sc = match drawn {
                Err(_) => panic!("case {i}: drawing run {run} of `{label}` panicked:\n{text}"),
                Ok(Err(e)) => {
                    panic!("case {i}: run {run} of `{label}` cannot be drawn: {e}\n{text}")
                }
                Ok(Ok(sc)) => sc,
            };
            let mut p = scenario::validate(&sc).unwrap_or_else(|e| {
                panic!("case {i}: run {run} of `{label}` is an invalid scenario: {e}\n{text}")
            });
            p.steps = p.steps.min(500);
            let m = catch_unwind(AssertUnwindSafe(|| {
                consensus_mc::sim::simulate(&p, &mut consensus_mc::sim::Workspace::new(), None)
            }))
            .unwrap_or_else(|_| panic!("case {i}: run {run} of `{label}` panicked\n{text}"));
            assert_ne!(
                m.outcome,
                consensus_mc::sim::Outcome::NonFinite,
                "case {i}: run {run} of `{label}`\n{text}"
            );
        }
    }
}

fn scenario_cases(n: usize) -> Vec<(String, Result<(), String>)> {
    let bases = shipped("sweeps/scenarios", "json");
    let mut rng = ChaCha8Rng::seed_from_u64(1313);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let (_, text) = &bases[i % bases.len()];
        let mut t = from_json(&serde_json::from_str(text).unwrap());
        mutate(&mut t, &mut rng);
        let mutated = if rng.random_bool(0.05) {
            text[..rng.random_range(0..text.len())].to_string()
        } else {
            serde_json::to_string_pretty(&to_json(&t)).unwrap()
        };
        let file = Path::new("fuzz.json");
        let res = catch_unwind(AssertUnwindSafe(|| {
            scenario::parse(&mutated, file).and_then(|sc| {
                scenario::validate(&sc)
                    .map(|_| ())
                    .map_err(|e| e.in_file(file))
            })
        }));
        let res = match res {
            Err(_) => panic!("case {i}: the scenario parser panicked on:\n{mutated}"),
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => {
                assert!(
                    located(&e, "fuzz.json"),
                    "case {i}: `{e}` names no field or line:\n{mutated}"
                );
                Err(e.to_string())
            }
        };
        out.push((mutated, res));
    }
    out
}

#[test]
fn sweep_parser_never_panics_and_locates_errors() {
    let cases = sweep_cases(IN_PROCESS);
    let invalid = cases.iter().filter(|c| c.1.is_err()).count();
    eprintln!(
        "{IN_PROCESS} mutated sweeps: {invalid} refused, {} valid",
        IN_PROCESS - invalid
    );
    assert!(
        invalid > IN_PROCESS / 2,
        "the mutations mostly break the sweep"
    );
    let drawn = DRAWN_RUNS.load(std::sync::atomic::Ordering::Relaxed);
    eprintln!("{drawn} accepted sweeps had their first runs drawn, validated and simulated");
    assert!(
        drawn > 200,
        "{drawn}: the draw check must see accepted sweeps"
    );
}

#[test]
fn scenario_parser_never_panics_and_locates_errors() {
    let cases = scenario_cases(IN_PROCESS);
    let invalid = cases.iter().filter(|c| c.1.is_err()).count();
    eprintln!(
        "{IN_PROCESS} mutated scenarios: {invalid} refused, {} valid",
        IN_PROCESS - invalid
    );
    assert!(
        invalid > IN_PROCESS / 2,
        "the mutations mostly break the scenario"
    );
}

#[test]
fn invalid_inputs_through_the_cli_exit_2_and_leave_nothing() {
    let d = tmpdir("fuzz-cli");
    let sweeps: Vec<_> = sweep_cases(2_000)
        .into_iter()
        .filter(|c| c.1.is_err())
        .take(THROUGH_CLI)
        .collect();
    let scenarios: Vec<_> = scenario_cases(2_000)
        .into_iter()
        .filter(|c| c.1.is_err())
        .take(THROUGH_CLI)
        .collect();
    assert_eq!((sweeps.len(), scenarios.len()), (THROUGH_CLI, THROUGH_CLI));
    for (i, (text, _)) in sweeps.iter().enumerate() {
        let input = d.join(format!("case{i}.toml"));
        std::fs::write(&input, text).unwrap();
        let out = d.join("out").join("x.arrow");
        let o = bin()
            .args([
                "run",
                input.to_str().unwrap(),
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "sweep case {i}: {e}\n{text}");
        assert!(e.contains(&format!("case{i}.toml")), "names the file: {e}");
        assert!(
            !d.join("out").exists(),
            "sweep case {i}: something was written"
        );
        std::fs::remove_file(&input).unwrap();
    }
    for (i, (text, _)) in scenarios.iter().enumerate() {
        let input = d.join(format!("case{i}.json"));
        std::fs::write(&input, text).unwrap();
        let trace = d.join("out").join("trace.arrow");
        let o = bin()
            .args([
                "simulate",
                input.to_str().unwrap(),
                "--trace",
                trace.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "scenario case {i}: {e}\n{text}");
        assert!(e.contains(&format!("case{i}.json")), "names the file: {e}");
        assert!(
            !d.join("out").exists(),
            "scenario case {i}: something was written"
        );
        std::fs::remove_file(&input).unwrap();
    }
    let left = std::fs::read_dir(&d).unwrap().count();
    assert_eq!(left, 0, "no file left behind");
}

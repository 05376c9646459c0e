//! The module graph of `core/src/` and `src/` (one tree: the `consensus-mc` crate re-exports
//! the core's modules under their own names) has no import cycles: every file is a module, and module `a`
//! depends on module `b` when `a`'s code (comments and its `#[cfg(test)]` part left out)
//! names a path `crate::b::...` or imports `super::b`. Edges between a module and its own
//! ancestors or descendants (a `mod.rs` and the files it declares) are not counted: Rust
//! requires those. Everything else must form a DAG, so that the shared vocabulary
//! (`spec`, `real`, `error`, ...) sits at the bottom and each layer reads only those below it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

type Module = Vec<String>;

/// The modules of both crates, by their paths in `consensus_mc`.
fn all_modules() -> BTreeMap<Module, String> {
    let mut out = modules(&core_src());
    out.extend(modules(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/src"
    ))));
    out
}

/// The core crate's sources, where the lists' files live.
fn core_src() -> std::path::PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/core/src")).to_path_buf()
}

fn modules(root: &Path) -> BTreeMap<Module, String> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().and_then(|x| x.to_str()) != Some("rs") {
                continue;
            }
            let rel = p.strip_prefix(root).unwrap().with_extension("");
            let mut m: Module = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if m.last().map(String::as_str) == Some("mod") {
                m.pop();
            }
            if m == ["lib"] || m == ["main"] {
                continue;
            }
            out.insert(m, std::fs::read_to_string(&p).unwrap());
        }
    }
    out
}

/// The code of a file without its comments and without its `#[cfg(test)]` tail.
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    };
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn ident_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// The paths that follow each occurrence of `prefix` (`crate::`, `super::`), as segments;
/// a brace group `{a, b::c}` gives each of its members.
fn paths_after(code: &str, prefix: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().last();
        rest = &rest[i + prefix.len()..];
        if before.is_some_and(ident_char) {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for member in group[..end].split(',') {
                let segs: Vec<String> = member
                    .trim()
                    .split("::")
                    .map(|s| s.trim().to_string())
                    .filter(|s| !s.is_empty() && s.chars().all(ident_char))
                    .collect();
                if !segs.is_empty() {
                    out.push(segs);
                }
            }
            continue;
        }
        let mut segs = Vec::new();
        let mut s = rest;
        loop {
            let n = s.find(|c: char| !ident_char(c)).unwrap_or(s.len());
            if n == 0 {
                break;
            }
            segs.push(s[..n].to_string());
            match s[n..].strip_prefix("::") {
                Some(t) => s = t,
                None => break,
            }
        }
        if !segs.is_empty() {
            out.push(segs);
        }
    }
    out
}

/// The deepest module a path names.
fn resolve(mods: &BTreeMap<Module, String>, path: &[String]) -> Option<Module> {
    (1..=path.len())
        .rev()
        .map(|k| path[..k].to_vec())
        .find(|m| mods.contains_key(m))
}

fn related(a: &Module, b: &Module) -> bool {
    a.starts_with(b) || b.starts_with(a)
}

fn edges(mods: &BTreeMap<Module, String>) -> BTreeMap<Module, BTreeSet<Module>> {
    let mut out = BTreeMap::new();
    for (m, text) in mods {
        let c = code(text);
        let mut deps = BTreeSet::new();
        for p in paths_after(&c, "crate::") {
            deps.extend(resolve(mods, &p));
        }
        // `super::` from a file is its parent module's child; `mod.rs` files count the same,
        // since their module path already dropped the `mod`.
        let parent: Module = m[..m.len().saturating_sub(1)].to_vec();
        for p in paths_after(&c, "super::") {
            let full: Vec<String> = parent.iter().cloned().chain(p).collect();
            deps.extend(resolve(mods, &full));
        }
        deps.retain(|d| !related(d, m));
        out.insert(m.clone(), deps);
    }
    out
}

/// A cycle of the graph, if there is one (depth-first search with colours).
fn find_cycle(g: &BTreeMap<Module, BTreeSet<Module>>) -> Option<Vec<Module>> {
    fn visit(
        v: &Module,
        g: &BTreeMap<Module, BTreeSet<Module>>,
        state: &mut BTreeMap<Module, u8>,
        path: &mut Vec<Module>,
    ) -> Option<Vec<Module>> {
        state.insert(v.clone(), 1);
        path.push(v.clone());
        for w in g.get(v).into_iter().flatten() {
            match state.get(w).copied().unwrap_or(0) {
                0 => {
                    if let Some(c) = visit(w, g, state, path) {
                        return Some(c);
                    }
                }
                1 => {
                    let i = path.iter().position(|p| p == w).unwrap();
                    let mut c = path[i..].to_vec();
                    c.push(w.clone());
                    return Some(c);
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(v.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for v in g.keys() {
        if state.get(v).copied().unwrap_or(0) == 0
            && let Some(c) = visit(v, g, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

fn name(m: &Module) -> String {
    m.join("::")
}

#[test]
fn the_module_graph_has_no_cycles() {
    let mods = all_modules();
    assert!(mods.len() > 40, "{} modules found", mods.len());
    let g = edges(&mods);
    // The reading sees the imports it should: the problem reads the shared vocabulary, the
    // engine reads the per-run code, a file's `super::` import of a sibling counts.
    let has = |a: &str, b: &str| {
        let key: Module = a.split("::").map(String::from).collect();
        g[&key].iter().any(|d| name(d) == b)
    };
    assert!(has("problem", "spec"));
    assert!(has("mc::engine", "mc::run"));
    assert!(has("graph::facts", "graph::spectra"));
    if let Some(c) = find_cycle(&g) {
        let c: Vec<String> = c.iter().map(name).collect();
        panic!("import cycle: {}", c.join(" -> "));
    }
}

/// The floors of the house, bottom first (issue 34): every folder (top-level module) of both
/// crates stands on one floor, and an import may go down or stay on its floor, never up. The
/// data travel the same way: vocabulary, the model, a scenario, the simulator, a sweep, the
/// results store, the engine and the analysis side by side, the studies built on both, and the
/// command line on top.
const FLOORS: &[(&str, &[&str])] = &[
    (
        "vocabulary",
        &[
            "spec",
            "real",
            "fastmath",
            "error",
            "io",
            "json",
            "text",
            "build_info",
            "stats",
        ],
    ),
    (
        "model",
        &[
            "graph",
            "uncertainty",
            "design",
            "problem",
            "plant",
            "controller",
            "effects",
        ],
    ),
    ("scenario", &["scenario", "conditions"]),
    ("simulator", &["sim", "extension"]),
    ("sweep", &["sweep"]),
    ("store", &["store"]),
    ("engine and analysis", &["mc", "analysis"]),
    ("studies", &["studies"]),
    ("main", &["cli"]),
];

/// The floor of a folder, by its index in [`FLOORS`].
fn floor_of(folder: &str) -> Option<usize> {
    FLOORS.iter().position(|(_, fs)| fs.contains(&folder))
}

/// The folder-level graph: folder `a` reads folder `b` when a module of `a` depends on a module
/// of `b` (`a != b`), with the module-level edges that make it.
fn folder_edges(
    g: &BTreeMap<Module, BTreeSet<Module>>,
) -> BTreeMap<String, BTreeMap<String, Vec<String>>> {
    let mut out: BTreeMap<String, BTreeMap<String, Vec<String>>> = BTreeMap::new();
    for (a, deps) in g {
        out.entry(a[0].clone()).or_default();
        for b in deps {
            if a[0] != b[0] {
                out.entry(a[0].clone())
                    .or_default()
                    .entry(b[0].clone())
                    .or_default()
                    .push(format!("{} -> {}", name(a), name(b)));
            }
        }
    }
    out
}

/// The arrows that run up a floor, each with the module-level edges that make it.
fn upward(fe: &BTreeMap<String, BTreeMap<String, Vec<String>>>) -> Vec<String> {
    let mut out = Vec::new();
    for (a, targets) in fe {
        for (b, why) in targets {
            if let (Some(fa), Some(fb)) = (floor_of(a), floor_of(b))
                && fb > fa
            {
                out.push(format!(
                    "{a} ({}) reads {b} ({}): {}",
                    FLOORS[fa].0,
                    FLOORS[fb].0,
                    why.join(", ")
                ));
            }
        }
    }
    out
}

/// The drawing of the floors that ARCHITECTURE.md shows: top floor first, each folder with the
/// folders it reads.
fn drawing(fe: &BTreeMap<String, BTreeMap<String, Vec<String>>>) -> String {
    let mut out = String::new();
    for (floor, folders) in FLOORS.iter().rev() {
        out.push_str(&format!("{floor}\n"));
        for f in *folders {
            let reads: Vec<&str> = fe
                .get(*f)
                .map(|t| t.keys().map(String::as_str).collect())
                .unwrap_or_default();
            if reads.is_empty() {
                out.push_str(&format!("    {f}\n"));
            } else {
                out.push_str(&format!("    {f} -> {}\n", reads.join(", ")));
            }
        }
    }
    out
}

#[test]
fn every_import_goes_down_a_floor_or_stays_on_it() {
    let mods = all_modules();
    let fe = folder_edges(&edges(&mods));
    let unplaced: Vec<&String> = fe.keys().filter(|f| floor_of(f).is_none()).collect();
    assert!(
        unplaced.is_empty(),
        "folders on no floor (add them to FLOORS in tests/architecture.rs and to ARCHITECTURE.md): {unplaced:?}"
    );
    let up = upward(&fe);
    assert!(
        up.is_empty(),
        "imports that run up a floor:\n{}",
        up.join("\n")
    );
    // ARCHITECTURE.md shows the graph as it is.
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/ARCHITECTURE.md")).unwrap();
    let drawn = drawing(&fe);
    assert!(
        doc.contains(&format!("```text\n{drawn}```")),
        "ARCHITECTURE.md's drawing of the floors is stale; it is now:\n```text\n{drawn}```"
    );
}

#[test]
fn an_import_up_a_floor_is_found() {
    let m = |s: &str| -> Module { s.split("::").map(String::from).collect() };
    let mut g = BTreeMap::new();
    g.insert(m("sim::step"), BTreeSet::from([m("store::row"), m("spec")]));
    g.insert(m("store::row"), BTreeSet::from([m("sim")]));
    let up = upward(&folder_edges(&g));
    assert_eq!(up.len(), 1, "{up:?}");
    assert!(
        up[0].starts_with("sim (simulator) reads store (store): sim::step -> store::row"),
        "{}",
        up[0]
    );
    g.remove(&m("sim::step"));
    assert!(upward(&folder_edges(&g)).is_empty());
}

/// The public types (`pub struct`, `enum`, `trait`, `type`) of a file's code, by name.
fn public_types(text: &str) -> Vec<String> {
    let c = code(text);
    let mut out = Vec::new();
    for line in c.lines() {
        let t = line.trim_start();
        let Some(rest) = t.strip_prefix("pub ") else {
            continue;
        };
        for kind in ["struct ", "enum ", "trait ", "type "] {
            if let Some(r) = rest.strip_prefix(kind) {
                let n: String = r.chars().take_while(|&c| ident_char(c)).collect();
                if !n.is_empty() {
                    out.push(n);
                }
            }
        }
    }
    out
}

/// One name per concept (issue 34): no two public types of the two crates share a name, so a
/// `Limits` is the velocity and input limits wherever it is read (the engine's are
/// `ResourceLimits`), an `Axis` a figure's axis (a sweep's is a `GridAxis`).
#[test]
fn no_two_public_types_share_a_name() {
    let mut seen: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (m, text) in all_modules() {
        for t in public_types(&text) {
            seen.entry(t).or_default().push(name(&m));
        }
    }
    let twice: Vec<String> = seen
        .iter()
        .filter(|(_, ms)| ms.len() > 1)
        .map(|(t, ms)| format!("{t}: {}", ms.join(", ")))
        .collect();
    assert!(
        twice.is_empty(),
        "public types with the same name:\n{}",
        twice.join("\n")
    );
    assert!(seen.contains_key("Limits") && seen.contains_key("ResourceLimits"));
    assert_eq!(
        public_types("pub struct A;\n// pub struct B;\npub(crate) struct C;\n    pub enum D { X }"),
        vec!["A".to_string(), "D".into()]
    );
}

#[test]
fn a_cycle_is_found_when_there_is_one() {
    let m = |s: &str| -> Module { s.split("::").map(String::from).collect() };
    let mut g = BTreeMap::new();
    g.insert(m("a"), BTreeSet::from([m("b")]));
    g.insert(m("b"), BTreeSet::from([m("c::d")]));
    g.insert(m("c::d"), BTreeSet::from([m("a")]));
    let c = find_cycle(&g).expect("a -> b -> c::d -> a");
    assert_eq!(c.first(), c.last());
    assert_eq!(c.len(), 4);
    g.insert(m("c::d"), BTreeSet::new());
    assert_eq!(find_cycle(&g), None);
    // The reader: crate paths, brace groups, super imports; comments left out.
    let text = "use crate::{spec::Limits, graph};\n// crate::mc::engine\nuse super::x::Y;\nlet a = crate::real::F8::splat(0.0);";
    let p = paths_after(&code(text), "crate::");
    assert_eq!(
        p,
        vec![
            vec!["spec".to_string(), "Limits".into()],
            vec!["graph".into()],
            vec!["real".into(), "F8".into(), "splat".into()],
        ]
    );
    assert_eq!(
        paths_after(&code(text), "super::"),
        vec![vec!["x".to_string(), "Y".into()]]
    );
}

/// Issue 18: a reference velocity is one file and one entry in `for_each_reference!`
/// (`spec.rs`). Each entry has its file, which implements `Reference` for the entry's type
/// and is the reference's name in scenarios and sweeps; and no source file outside
/// `controller/reference/` names a reference other than the default `tanh` (the only
/// dispatch is `reference::with`, generated from the list).
/// The file `controller/<folder>/<file>.rs` of a list entry implements `trait_` for its type.
fn implements(root: &Path, folder: &str, file: &str, trait_: &str, ty: &str) {
    let path = root.join(format!("controller/{folder}/{file}.rs"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        text.contains(&format!("impl {trait_} for {ty} {{")),
        "{} implements {trait_} for {ty}",
        path.display()
    );
}

/// No module outside `controller/<folder>/` and `spec` names `<enum_>::<ty>` for a type of
/// `types`: a list entry's facts belong in its file.
fn named_only_in(folder: &str, enum_: &str, types: &[String]) {
    for (m, text) in &all_modules() {
        if m.starts_with(&["controller".to_string(), folder.to_string()]) || m == &["spec"] {
            continue;
        }
        for ty in types {
            let named = format!("{enum_}::{ty}");
            assert!(
                !code(text).contains(&named),
                "{} names {named}: its facts belong in its file (controller/{folder}/)",
                name(m)
            );
        }
    }
}

#[test]
fn a_reference_is_one_file_and_one_entry_in_the_list() {
    use consensus_mc::controller::reference::facts;
    use consensus_mc::scenario::ReferenceKind;
    let root = &core_src();
    assert!(ReferenceKind::ALL.len() >= 4);
    for &kind in ReferenceKind::ALL {
        let ty = format!("{kind:?}");
        implements(root, "reference", kind.name(), "Reference", &ty);
        assert_eq!(
            serde_json::to_string(&kind).unwrap(),
            format!("\"{}\"", kind.name()),
            "the scenario name of {ty} is its file's name"
        );
        assert_eq!(facts(kind).kind, kind);
    }
    // The tanh reference is the default one: a baseline's problem and the sweep's placeholder
    // scenario carry it, so it may be named anywhere.
    let types: Vec<String> = ReferenceKind::ALL
        .iter()
        .filter(|&&k| k != ReferenceKind::Tanh)
        .map(|k| format!("{k:?}"))
        .collect();
    named_only_in("reference", "ReferenceKind", &types);
}

/// The example of ARCHITECTURE.md ("A new reference velocity"): a softsign reference written
/// against the public trait compiles, has the defaults it should, and its law is what it says.
#[test]
fn a_new_reference_is_written_as_architecture_md_shows() {
    use consensus_mc::controller::GainsOf;
    use consensus_mc::controller::reference::{Cover, GraphNeed, Reference};
    use consensus_mc::fastmath::{Exact, Math};
    use consensus_mc::real::Real;

    #[derive(Debug, Clone, Copy)]
    pub struct Softsign;

    impl Reference for Softsign {
        fn cover(_manipulator: bool, _symmetric: bool) -> Cover {
            Cover {
                result: "softsign reference (no theorem)",
                equations: "none",
                proven: false,
                theorem: false,
                note: Some("beyond the paper: no theorem covers the softsign reference"),
            }
        }
        fn r<M: Math, T: Real>(&self, g: &impl GainsOf<T>, i: usize, eta: T, _: T, _: T) -> T {
            let y = eta * g.kap(i);
            g.v_r() - y / (y.abs() + 1.0) * g.m()
        }
    }

    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/ARCHITECTURE.md")).unwrap();
    assert!(doc.contains("pub struct Softsign;") && doc.contains("`Softsign softsign,`"));
    assert_eq!(Softsign::GRAPH, GraphNeed::StronglyConnected);
    const { assert!(!Softsign::GRAPH_FREE && !Softsign::FILTER_STATE && !Softsign::LYAPUNOV) };
    assert!(!Softsign::cover(true, false).theorem);
    let (_, p) = consensus_mc::scenario::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sweeps/scenarios/thm1_symmetric.json"
    )))
    .unwrap();
    let g = &p.gains;
    for eta in [-1e3, -1.0, 0.0, 0.3, 1e3] {
        let r = Softsign.r::<Exact, f64>(g, 0, eta, 0.0, 0.0);
        let y = eta * GainsOf::<f64>::kap(g, 0);
        assert_eq!(r, g.v_r - y / (y.abs() + 1.0) * g.m);
        assert!((r - g.v_r).abs() < g.m);
    }
}

/// Issue 18: a baseline is one file and one entry in `for_each_baseline!` (`spec.rs`). Each
/// entry has its file `controller/baseline/<name>.rs`, which implements `Baseline` for the
/// entry's type, and its name is its `kind` in scenarios and sweeps; no source file outside
/// `controller/baseline/` and `spec.rs` names a baseline's `LawSpec` variant (the only dispatch
/// is `baseline::with`, generated from the list).
#[test]
fn a_baseline_is_one_file_and_one_entry_in_the_list() {
    use consensus_mc::controller::baseline::defaults;
    let root = &core_src();
    let laws = defaults();
    assert!(laws.len() >= 5);
    let mut types = Vec::new();
    for law in &laws {
        let debug = format!("{law:?}");
        let ty = debug.split([' ', '{']).next().unwrap().to_string();
        implements(root, "baseline", law.name(), "Baseline", &ty);
        let json = serde_json::to_value(law).unwrap();
        assert_eq!(
            json["kind"],
            law.name(),
            "the scenario kind of {ty} is its file's name"
        );
        types.push(ty);
    }
    named_only_in("baseline", "LawSpec", &types);
}

/// The example of ARCHITECTURE.md ("A new baseline law"): a smoothly saturated PD law written
/// against the public traits compiles, runs in the step loop, and keeps `|u| <= u_max`.
#[test]
fn a_new_baseline_is_written_as_architecture_md_shows() {
    use consensus_mc::controller::baseline::Baseline;
    use consensus_mc::controller::law::Law;
    use consensus_mc::controller::{GainsOf, Setting};
    use consensus_mc::fastmath::{Exact, Math};
    use consensus_mc::plant::DoubleIntegrator;
    use consensus_mc::real::Real;
    use consensus_mc::sim::{Workspace, run};
    use consensus_mc::spec::{Information, Limits};

    // What the list entry declares (here by hand: the entry would declare it).
    #[derive(Debug, Clone, Copy)]
    pub struct TanhPd {
        pub k_p: f64,
        pub k_d: f64,
    }

    impl Baseline for TanhPd {
        const INFORMATION: Information = Information::PAPER;
        type Law = Self;
        fn law(&self, _: &Limits) -> Self {
            *self
        }
    }

    impl Law for TanhPd {
        #[inline(always)]
        fn control<M: Math, T: Real>(
            &self,
            p: &impl Setting<T>,
            _: usize,
            eta: T,
            _: T,
            v: T,
            _: T,
        ) -> (T, T, T) {
            let (u_max, v_r) = (p.problem().limits.u_max, p.gains().v_r());
            let e = v - v_r;
            (M::tanh(eta * -self.k_p - e * self.k_d) * u_max, e, v_r)
        }
    }

    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/ARCHITECTURE.md")).unwrap();
    assert!(doc.contains("impl Baseline for TanhPd {") && doc.contains("TanhPd tanh_pd {"));
    let (_, p) = consensus_mc::scenario::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sweeps/scenarios/thm1_symmetric.json"
    )))
    .unwrap();
    let law = TanhPd { k_p: 1.0, k_d: 2.0 }.law(&p.limits);
    let m = run::<_, _, Exact>(&p, DoubleIntegrator, law, &mut Workspace::default(), None);
    assert!(m.peak_abs_u <= p.limits.u_max && m.peak_abs_u > 0.0);
    assert!(m.final_disagreement.is_finite());
}

/// Issue 18: a switching term is one file and one entry in `for_each_switching!` (`spec.rs`).
/// Each entry has its file `controller/switching/<name>.rs`, which implements `Term` for the
/// entry's type, and its name is its `kind` in scenarios and sweeps; no source file outside
/// `controller/switching/` and `spec.rs` names a `SwitchingSpec` variant (the only dispatch is
/// `switching::with`, generated from the list).
#[test]
fn a_switching_term_is_one_file_and_one_entry_in_the_list() {
    use consensus_mc::spec::SwitchingSpec;
    let root = &core_src();
    assert!(SwitchingSpec::ALL.len() >= 3);
    assert_eq!(SwitchingSpec::default().name(), "sign");
    let mut types = Vec::new();
    for name in SwitchingSpec::ALL {
        let ty: String = name
            .split('_')
            .map(|w| w[..1].to_uppercase() + &w[1..])
            .collect();
        implements(root, "switching", name, "Term", &ty);
        types.push(ty);
    }
    for spec in [
        SwitchingSpec::default(),
        serde_json::from_str(r#"{"kind": "boundary_layer", "phi": 0.1}"#).unwrap(),
        serde_json::from_str(r#"{"kind": "implicit"}"#).unwrap(),
    ] {
        let json = serde_json::to_value(spec).unwrap();
        assert_eq!(
            json["kind"],
            spec.name(),
            "the scenario kind is the file's name"
        );
        assert!(
            format!("{spec:?}").starts_with(
                &types[SwitchingSpec::ALL
                    .iter()
                    .position(|n| *n == spec.name())
                    .unwrap()]
            )
        );
    }
    named_only_in("switching", "SwitchingSpec", &types);
}

/// The example of ARCHITECTURE.md ("A new switching term"): a smooth sign written against the
/// public traits compiles, runs in the step loop with the paper's tanh reference, and keeps
/// `|u| <= u_max`.
#[test]
fn a_new_switching_term_is_written_as_architecture_md_shows() {
    use consensus_mc::controller::GainsOf;
    use consensus_mc::controller::law::PaperLaw;
    use consensus_mc::controller::reference::Tanh;
    use consensus_mc::controller::switching::{Switching, Term};
    use consensus_mc::fastmath::Exact;
    use consensus_mc::plant::DoubleIntegrator;
    use consensus_mc::real::Real;
    use consensus_mc::sim::{Workspace, run};

    // What the list entry declares (here by hand: the entry would declare it).
    #[derive(Debug, Clone, Copy)]
    pub struct SmoothSign {
        pub eps: f64,
    }

    impl Term for SmoothSign {
        type Switching = Self;
        fn switching(&self, _h: f64, _b_min: f64) -> Self {
            *self
        }
        fn given_width(&self) -> Option<f64> {
            Some(self.eps)
        }
    }

    impl Switching for SmoothSign {
        #[inline(always)]
        fn value<T: Real>(&self, _: &impl GainsOf<T>, _: usize, e: T, _: T) -> T {
            e / (e.abs() + self.eps)
        }
    }

    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/ARCHITECTURE.md")).unwrap();
    assert!(
        doc.contains("impl Term for SmoothSign {")
            && doc.contains("SmoothSign smooth_sign { eps: f64, },")
    );
    const { assert!(!SmoothSign::THEOREMS) };
    let (_, p) = consensus_mc::scenario::load(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sweeps/scenarios/thm1_symmetric.json"
    )))
    .unwrap();
    let s = SmoothSign { eps: 0.05 };
    assert_eq!(
        s.layer_width(p.h, p.limits.b_min, &p.gains.alpha),
        Some(0.05)
    );
    let g = &p.gains;
    for e in [-1e3, -0.05, 0.0, 0.05, 1e3] {
        let v = s.switching(p.h, p.limits.b_min).value(g, 0, e, 0.0);
        assert!(v.abs() < 1.0 && v * e >= 0.0);
    }
    let law = PaperLaw {
        reference: Tanh,
        switching: s.switching(p.h, p.limits.b_min),
    };
    let m = run::<_, _, Exact>(&p, DoubleIntegrator, law, &mut Workspace::default(), None);
    assert!(m.peak_abs_u <= p.limits.u_max && m.peak_abs_u > 0.0);
    assert!(m.final_disagreement.is_finite());
}

/// Issue 34: a per-agent implementation effect is one file and one entry in
/// `for_each_effect!` (`spec.rs`). Each entry has its file `effects/<name>.rs`, which
/// implements `AgentEffect` for the entry's type, and its name is its field of `EffectsSpec`,
/// its sweep key and its results column; no module outside `effects/` and `spec` names its
/// type.
#[test]
fn an_effect_is_one_file_and_one_entry_in_the_list() {
    use consensus_mc::effects::AgentEffects;
    use consensus_mc::store::row::EFFECT_COLUMNS;
    let root = &core_src();
    assert!(AgentEffects::NAMES.len() >= 2);
    let mut types = Vec::new();
    for name in AgentEffects::NAMES {
        let ty: String = name
            .split('_')
            .map(|w| w[..1].to_uppercase() + &w[1..])
            .collect();
        let path = root.join(format!("effects/{name}.rs"));
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            text.contains(&format!("impl AgentEffect for {ty} {{")),
            "{} implements AgentEffect for {ty}",
            path.display()
        );
        let spec: consensus_mc::spec::EffectsSpec =
            serde_json::from_str(&format!(r#"{{"{name}": 1.0}}"#)).unwrap();
        assert_ne!(spec, Default::default(), "{name} is a field of EffectsSpec");
        assert!(
            EFFECT_COLUMNS.iter().any(|c| c.0 == *name),
            "{name} is a results column"
        );
        types.push(ty);
    }
    for (m, text) in &all_modules() {
        // The list names each type in `spec`; only the files and `effects/mod.rs` read it.
        if m.first().map(String::as_str) == Some("effects") || m == &["spec"] {
            continue;
        }
        for ty in &types {
            assert!(
                !code(text).contains(ty.as_str()),
                "{} names {ty}: its facts belong in its file (effects/)",
                name(m)
            );
        }
    }
}

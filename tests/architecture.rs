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

/// A recipe's block in ARCHITECTURE.md: the code of a fence right after a line
/// `<!-- recipe NAME: entry LIST -->` (inserted as the last entry of the list macro `LIST`)
/// or `<!-- recipe NAME: file PATH -->` (written to `PATH`).
#[derive(Debug)]
struct Block {
    recipe: String,
    action: String,
    target: String,
    code: String,
}

fn recipe_blocks(doc: &str) -> Vec<Block> {
    let lines: Vec<&str> = doc.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(rest) = line.trim().strip_prefix("<!-- recipe ") else {
            continue;
        };
        let rest = rest
            .strip_suffix("-->")
            .expect("a recipe marker ends with -->")
            .trim();
        let (recipe, what) = rest
            .split_once(": ")
            .expect("<!-- recipe NAME: ACTION TARGET -->");
        let (action, target) = what.split_once(' ').expect("an action and its target");
        let fence = lines[i + 1];
        let indent = fence.len() - fence.trim_start().len();
        assert_eq!(
            fence.trim(),
            "```rust",
            "line {}: a ```rust fence follows a recipe marker",
            i + 2
        );
        let body: Vec<&str> = lines[i + 2..]
            .iter()
            .take_while(|l| l.trim() != "```")
            .map(|l| l.get(indent..).unwrap_or("").trim_end())
            .collect();
        out.push(Block {
            recipe: recipe.into(),
            action: action.into(),
            target: target.into(),
            code: body.join("\n") + "\n",
        });
    }
    out
}

/// Copies the workspace's sources (not `target/`, `.git/` or `results/`) to `to`.
fn copy_sources(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let name = e.file_name();
        let name = name.to_string_lossy();
        if from == Path::new(env!("CARGO_MANIFEST_DIR"))
            && (name.starts_with("target") || name == ".git" || name == "results")
        {
            continue;
        }
        let (src, dst) = (e.path(), to.join(&*name));
        if e.file_type().unwrap().is_dir() {
            copy_sources(&src, &dst);
        } else {
            std::fs::copy(&src, &dst).unwrap();
        }
    }
}

/// The source file under `root` (`core/src/`, `src/`) whose text `has`.
fn source_with(root: &Path, has: &dyn Fn(&str) -> bool) -> Option<(std::path::PathBuf, String)> {
    let mut stack = vec![root.join("core/src"), root.join("src")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let text = std::fs::read_to_string(&p).unwrap();
                if has(&text) {
                    return Some((p, text));
                }
            }
        }
    }
    None
}

/// Inserts `entry` as the last entry of the list `list`: a list macro (`macro_rules! list {
/// ($then:ident) => { $then! { ... } }; }`) or a macro invoked on a list at the start of a
/// line (`list! { ... }`), found among the sources under `root`; indented as the list's
/// first entry.
fn insert_entry(root: &Path, list: &str, entry: &str) {
    let def = format!("macro_rules! {list} {{");
    let call = format!("\n{list}! {{\n");
    let (path, text) = source_with(root, &|t: &str| {
        t.find(&def).is_some_and(|d| t[d..].contains("$then! {"))
    })
    .or_else(|| source_with(root, &|t: &str| t.contains(&call)))
    .unwrap_or_else(|| panic!("no list {list} in the sources"));
    let open = match text.find(&def).filter(|&d| text[d..].contains("$then! {")) {
        Some(d) => d + text[d..].find("$then! {").unwrap() + 8,
        None => text.find(&call).unwrap() + call.len() - 1,
    };
    // The matching brace, counting braces outside line comments (the entries' docs hold some).
    let (mut depth, mut at) = (1usize, open);
    'lines: for line in text[open..].split_inclusive('\n') {
        let code = line.split("//").next().unwrap();
        for (k, ch) in code.char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        at += k;
                        break 'lines;
                    }
                }
                _ => {}
            }
        }
        at += line.len();
    }
    assert_eq!(depth, 0, "{list}: unbalanced braces");
    // Before the closing brace's line, indented as the first entry is.
    let line_start = text[..at].rfind('\n').unwrap() + 1;
    let first = text[open..].lines().nth(1).unwrap_or("");
    let indent = &first[..first.len() - first.trim_start().len()];
    let own = entry
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.len() - l.trim_start().len())
        .min()
        .unwrap_or(0);
    let indented: String = entry
        .lines()
        .map(|l| match l.get(own..) {
            Some(rest) if !rest.is_empty() => format!("{indent}{rest}\n"),
            _ => "\n".to_string(),
        })
        .collect();
    let patched = format!("{}{indented}{}", &text[..line_start], &text[line_start..]);
    std::fs::write(&path, patched).unwrap();
}

/// Inserts the lines of `edit` after its first line, which is a line of `path`, there once.
fn insert_after_anchor(path: &Path, edit: &str) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (anchor, rest) = edit
        .split_once('\n')
        .expect("an anchor line and the lines to insert");
    let at: Vec<usize> = text
        .match_indices(&format!("\n{anchor}\n"))
        .map(|(i, _)| i)
        .collect();
    assert_eq!(
        at.len(),
        1,
        "{}: the anchor {anchor:?} once",
        path.display()
    );
    let end = at[0] + anchor.len() + 2;
    std::fs::write(path, format!("{}{rest}{}", &text[..end], &text[end..])).unwrap();
}

/// The change recipes of ARCHITECTURE.md ("Where each kind of change goes") are checked by
/// doing them: a copy of the workspace gets every marked block (each entry inserted as the
/// last of its list, each file written), is built, and runs each recipe's check
/// `tests/recipes/NAME.rs`, its own `tests/architecture.rs` (the new entries are each one file
/// and one list entry, the floors hold) and `tests/lanes.rs` (the new laws in lanes, bit for
/// bit with the scalar loop, through `controller::every_law`). The copy builds into this
/// build's target folder, so only the workspace's own crates are compiled again.
#[test]
fn every_recipe_compiles_and_runs_as_written() {
    if std::env::var_os("CONSENSUS_MC_RECIPE_COPY").is_some() {
        return; // the copy itself: no copy of the copy
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let blocks = recipe_blocks(&doc);
    let mut recipes: Vec<&str> = blocks.iter().map(|b| b.recipe.as_str()).collect();
    recipes.dedup();
    for want in ["reference", "switching", "baseline", "metric", "effect"] {
        assert!(
            recipes.contains(&want),
            "ARCHITECTURE.md marks the {want} recipe's blocks"
        );
    }
    // target/<profile>/deps/<this test>: build the copy with the same profile, into the same
    // target folder.
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap();
    let target = profile_dir.parent().unwrap();
    let copy = target.join("recipes/workspace");
    if copy.exists() {
        std::fs::remove_dir_all(&copy).unwrap_or_else(|e| panic!("{}: {e}", copy.display()));
    }
    copy_sources(root, &copy);
    // Cargo names a workspace crate's artifacts by its name and version, not by where it
    // sits: with a version of its own the copy's crates never overwrite this build's, while
    // the registry's crates, built once, are shared.
    for manifest in [
        "Cargo.toml",
        "core/Cargo.toml",
        "cli/Cargo.toml",
        "examples/custom-law/Cargo.toml",
    ] {
        let path = copy.join(manifest);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains("\nversion = \"0.1.0\"\n"),
            "{manifest}: version 0.1.0"
        );
        std::fs::write(
            &path,
            text.replacen(
                "\nversion = \"0.1.0\"\n",
                "\nversion = \"0.1.0-recipe\"\n",
                1,
            ),
        )
        .unwrap();
    }
    for b in &blocks {
        match b.action.as_str() {
            "entry" => insert_entry(&copy, &b.target, &b.code),
            "edit" => insert_after_anchor(&copy.join(&b.target), &b.code),
            "file" => {
                let path = copy.join(&b.target);
                assert!(!path.exists(), "{}: {} exists already", b.recipe, b.target);
                std::fs::write(path, &b.code).unwrap();
            }
            other => panic!("{}: unknown recipe action {other}", b.recipe),
        }
    }
    let mut cmd = std::process::Command::new(std::env::var("CARGO").unwrap_or("cargo".into()));
    cmd.current_dir(&copy)
        .env("CARGO_TARGET_DIR", target)
        .env("CONSENSUS_MC_RECIPE_COPY", "1")
        .args([
            "test",
            "--offline",
            "-p",
            "consensus-mc",
            "--test",
            "architecture",
            "--test",
            "lanes",
        ]);
    if profile_dir.file_name().is_some_and(|p| p == "release") {
        cmd.arg("--release");
    }
    for r in &recipes {
        let check = root.join(format!("tests/recipes/{r}.rs"));
        assert!(check.exists(), "{r}: its check tests/recipes/{r}.rs");
        std::fs::copy(&check, copy.join(format!("tests/recipe_{r}.rs"))).unwrap();
        cmd.args(["--test", &format!("recipe_{r}")]);
    }
    let out = cmd.output().unwrap();
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "the recipes applied to {}:\n{text}",
        copy.display()
    );
    for r in &recipes {
        assert!(
            text.contains(&format!("recipe_{r}")),
            "{r}: its check ran\n{text}"
        );
    }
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

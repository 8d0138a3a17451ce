//! No module circle inside a crate (docs/architecture.md, "Crates"): in each crate the top-level
//! modules import each other in one direction only — data types and their checks below, what is
//! built from them above. A module file's imports are its `crate::NAME` paths (also inside
//! `use crate::{…}` groups and through the crate root's `pub use module::Item` re-exports); a
//! submodule (`src/a/b.rs`) counts as its top-level module `a`. The test fails naming every circle
//! (the modules of each strongly connected component of the import graph).
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The crates whose modules must form no circle.
const CRATES: &[&str] = &["coop-sim", "coop-scenario", "coop-runs", "coop-system"];

/// The other crates checked the same way.
const MORE_CRATES: &[&str] = &[
    "coop-log",
    "coop-dynamics",
    "coop-control",
    "coop-linalg",
    "coop-cli",
    "coop-py",
    "coop-ros",
    "coop-ffi",
    "coop-plot",
    "coop-testkit",
];

/// Source text without `//` comments (line and doc comments), so that a doc link
/// (`[`crate::run_scenario`]`) is not an import.
fn code(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(p) if !l[..p].contains('"') => &l[..p],
            _ => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The first path segment of every item of a `use` tree body (`a::X, b::{Y, Z}, c`), at the
/// top nesting level.
fn group_heads(body: &str) -> Vec<String> {
    let mut heads = Vec::new();
    let (mut depth, mut start) = (0usize, 0usize);
    let b = body.as_bytes();
    for i in 0..=b.len() {
        let c = if i < b.len() { b[i] } else { b',' };
        match c {
            b'{' => depth += 1,
            b'}' => depth = depth.saturating_sub(1),
            b',' if depth == 0 => {
                let item = body[start..i].trim();
                let head: String = item
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !head.is_empty() {
                    heads.push(head);
                }
                start = i + 1;
            }
            _ => {}
        }
    }
    heads
}

/// The identifiers that follow `crate::` in `text` (for `crate::{…}`, each item's first segment).
fn crate_paths(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(p) = rest.find("crate::") {
        let before = rest[..p].chars().next_back();
        rest = &rest[p + "crate::".len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
            continue;
        }
        if let Some(body) = rest.strip_prefix('{') {
            let mut depth = 1;
            let end = body
                .char_indices()
                .find(|&(_, c)| {
                    match c {
                        '{' => depth += 1,
                        '}' => depth -= 1,
                        _ => {}
                    }
                    depth == 0
                })
                .map_or(body.len(), |(i, _)| i);
            out.extend(group_heads(&body[..end]));
        } else {
            let head: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !head.is_empty() {
                out.push(head);
            }
        }
    }
    out
}

/// The top-level module imports of a crate's `src/`: module → modules it names.
fn import_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    crate::function_length::rust_files(src, &mut files);
    let top = |f: &Path| -> String {
        let rel = f.strip_prefix(src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        first.trim_end_matches(".rs").to_string()
    };
    let modules: BTreeSet<String> = files
        .iter()
        .map(|f| top(f))
        .filter(|m| m != "lib" && m != "main")
        .collect();
    // The crate root's re-exports: item name → defining module (`pub use m::{A, B};`, `pub use m::A;`).
    let root_file = if src.join("lib.rs").exists() {
        "lib.rs"
    } else {
        "main.rs"
    };
    let root = code(&std::fs::read_to_string(src.join(root_file)).unwrap_or_default());
    let mut reexport = BTreeMap::new();
    for stmt in root.split(';') {
        let Some(u) = stmt.trim().strip_prefix("pub use ") else {
            continue;
        };
        let u = u.trim();
        let Some((m, items)) = u.split_once("::") else {
            continue;
        };
        if !modules.contains(m) {
            continue;
        }
        let items = items.trim();
        let items = items
            .strip_prefix('{')
            .and_then(|s| s.strip_suffix('}'))
            .unwrap_or(items);
        for item in items.split(',') {
            let name = item.rsplit("::").next().unwrap_or("").trim();
            let name = name.rsplit(" as ").next().unwrap_or(name).trim();
            if !name.is_empty() {
                reexport.insert(name.to_string(), m.to_string());
            }
        }
    }
    let mut graph: BTreeMap<String, BTreeSet<String>> = modules
        .iter()
        .map(|m| (m.clone(), BTreeSet::new()))
        .collect();
    for f in &files {
        let from = top(f);
        if !modules.contains(&from) {
            continue;
        }
        let text = code(&std::fs::read_to_string(f).unwrap());
        for head in crate_paths(&text) {
            let to = if modules.contains(&head) {
                Some(head)
            } else {
                reexport.get(&head).cloned()
            };
            if let Some(to) = to.filter(|t| *t != from) {
                graph.get_mut(&from).unwrap().insert(to);
            }
        }
    }
    graph
}

/// The strongly connected components of more than one module (Tarjan's algorithm).
fn circles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct Tarjan<'a> {
        graph: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        next: usize,
        out: Vec<Vec<String>>,
    }
    impl<'a> Tarjan<'a> {
        fn visit(&mut self, v: &'a str) {
            self.index.insert(v, self.next);
            self.low.insert(v, self.next);
            self.next += 1;
            self.stack.push(v);
            self.on_stack.insert(v);
            for w in &self.graph[v] {
                let w = w.as_str();
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let lw = self.low[w];
                    let lv = self.low.get_mut(v).unwrap();
                    *lv = (*lv).min(lw);
                } else if self.on_stack.contains(w) {
                    let iw = self.index[w];
                    let lv = self.low.get_mut(v).unwrap();
                    *lv = (*lv).min(iw);
                }
            }
            if self.low[v] == self.index[v] {
                let mut comp = Vec::new();
                while let Some(w) = self.stack.pop() {
                    self.on_stack.remove(w);
                    comp.push(w.to_string());
                    if w == v {
                        break;
                    }
                }
                if comp.len() > 1 {
                    comp.sort();
                    self.out.push(comp);
                }
            }
        }
    }
    let mut t = Tarjan {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !t.index.contains_key(v.as_str()) {
            t.visit(v);
        }
    }
    t.out
}

#[test]
fn the_checker_finds_a_circle() {
    let g: BTreeMap<String, BTreeSet<String>> = [
        ("a", vec!["b"]),
        ("b", vec!["c"]),
        ("c", vec!["a"]),
        ("d", vec!["a"]),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.into_iter().map(str::to_string).collect()))
    .collect();
    assert_eq!(circles(&g), vec![vec!["a", "b", "c"]]);
    assert_eq!(
        crate_paths("use crate::{a::X, b::{c, d}, e};\nlet x = crate::f::g(); my_crate::h"),
        vec!["a", "b", "e", "f"]
    );
}

#[test]
fn no_module_circle_in_the_split_crates() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut found = Vec::new();
    for name in CRATES.iter().chain(MORE_CRATES) {
        let src = repo.join("crates").join(name).join("src");
        assert!(
            src.join("lib.rs").exists() || src.join("main.rs").exists(),
            "{}: no lib.rs or main.rs",
            src.display()
        );
        let graph = import_graph(&src);
        // The split crates have many modules (a wrong path would find none); coop-ffi has one file.
        assert!(
            graph.len() > 2 || (MORE_CRATES.contains(name) && graph.is_empty()),
            "{name}: only {} modules found",
            graph.len()
        );
        for c in circles(&graph) {
            found.push(format!("{name}: {}", c.join(" ↔ ")));
        }
    }
    assert!(found.is_empty(), "module circles:\n{}", found.join("\n"));
}

/// Inside coop-runs' `sweep` (a module tree: parse, plan, results, execute, merge, lock over
/// error), the parts import each other (`super::NAME`) in one direction only too.
#[test]
fn no_circle_among_the_sweep_parts() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/coop-runs/src/sweep");
    let mut files = Vec::new();
    crate::function_length::rust_files(&dir, &mut files);
    let part = |f: &Path| f.file_stem().unwrap().to_string_lossy().into_owned();
    let parts: BTreeSet<String> = files
        .iter()
        .map(|f| part(f))
        .filter(|p| p != "mod")
        .collect();
    let mut graph: BTreeMap<String, BTreeSet<String>> =
        parts.iter().map(|p| (p.clone(), BTreeSet::new())).collect();
    for f in &files {
        let from = part(f);
        if from == "mod" {
            continue;
        }
        // `super::` read as `crate::` so that `crate_paths` finds the sibling named.
        let text = code(&std::fs::read_to_string(f).unwrap()).replace("super::", "crate::");
        for head in crate_paths(&text) {
            if parts.contains(&head) && head != from {
                graph.get_mut(&from).unwrap().insert(head);
            }
        }
    }
    assert!(
        graph.len() >= 6 && graph["execute"].contains("plan"),
        "sweep parts not found: {graph:?}"
    );
    let found = circles(&graph);
    assert!(found.is_empty(), "circles among sweep's parts: {found:?}");
}

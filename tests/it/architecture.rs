//! The crate's module graph has no cycle: dependencies point one way (see
//! `docs/architecture.md`).
//!
//! The graph is read from the source, not from the compiler: every `src/**/*.rs` outside
//! `#[cfg(test)]` code, each `crate::a::b::…` and `super::…` path resolved to the longest
//! module prefix that exists. A module may name its own descendants (a parent declares and
//! re-exports its children); every other edge counts, a child's use of its parent's items
//! included.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Module path (`record::rrd`) of a source file below `src/`.
fn module_of(rel: &Path) -> String {
    let mut parts: Vec<String> = rel
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
        parts.pop();
    }
    parts.join("::")
}

/// The text of a file without its `#[cfg(test)]` items (test modules may use anything)
/// and without comments.
fn non_test_code(text: &str) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let t = line.trim_start();
        if t.starts_with("//") {
            continue;
        }
        if t.starts_with("#[cfg(test)]") {
            // Skip the next item: up to its matching closing brace (or its `;`).
            let mut depth = 0i32;
            let mut opened = false;
            for l in lines.by_ref() {
                depth += l.matches('{').count() as i32 - l.matches('}').count() as i32;
                opened |= l.contains('{');
                if (opened && depth <= 0) || (!opened && l.trim_end().ends_with(';')) {
                    break;
                }
            }
            continue;
        }
        out.push_str(line.split("//").next().unwrap_or(""));
        out.push('\n');
    }
    out
}

/// The module paths a piece of code names: `crate::a::b` and `super::x` (from `module`),
/// each as the list of its segments.
fn named_paths(module: &str, code: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let word = |c: char| c.is_alphanumeric() || c == '_';
    let mut i = 0;
    while i < bytes.len() {
        let rest: String = bytes[i..bytes.len().min(i + 7)].iter().collect();
        let starts = (rest.starts_with("crate::") || rest.starts_with("super::"))
            && (i == 0 || !word(bytes[i - 1]));
        if !starts {
            i += 1;
            continue;
        }
        // Read `seg::seg::…` (stopping at `{`, `*` or anything else).
        let mut segs: Vec<String> = Vec::new();
        let mut j = i;
        loop {
            let s = j;
            while j < bytes.len() && word(bytes[j]) {
                j += 1;
            }
            segs.push(bytes[s..j].iter().collect());
            if j + 1 < bytes.len() && bytes[j] == ':' && bytes[j + 1] == ':' {
                j += 2;
                if j < bytes.len() && word(bytes[j]) {
                    continue;
                }
            }
            break;
        }
        // Braced groups: `crate::a::{b, c::D}` names a::b and a::c.
        let mut base: Vec<String> = Vec::new();
        let mut k = 0;
        while k < segs.len() && segs[k] == "super" {
            k += 1;
        }
        if segs[0] == "crate" {
            base.extend(segs[1..].iter().cloned());
        } else {
            let mut m: Vec<String> = module.split("::").map(String::from).collect();
            for _ in 0..k {
                m.pop();
            }
            m.extend(segs[k..].iter().cloned());
            base = m;
        }
        if j < bytes.len() && bytes[j] == '{' {
            let mut depth = 0;
            let mut e = j;
            while e < bytes.len() {
                match bytes[e] {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    _ => {}
                }
                e += 1;
            }
            let inner: String = bytes[j + 1..e.min(bytes.len())].iter().collect();
            for item in inner.split(',') {
                let first = item.trim().split("::").next().unwrap_or("").trim();
                if !first.is_empty() && first.chars().all(word) {
                    let mut p = base.clone();
                    p.push(first.to_string());
                    out.push(p);
                }
            }
            if base.is_empty() {
                i = e;
                continue;
            }
        }
        if !base.is_empty() {
            out.push(base);
        }
        i = j.max(i + 1);
    }
    out
}

/// The longest prefix of `path` that is a module of `modules`.
fn resolve(path: &[String], modules: &BTreeSet<String>) -> Option<String> {
    (1..=path.len())
        .rev()
        .map(|n| path[..n].join("::"))
        .find(|m| modules.contains(m))
}

/// Edges between modules, without a module's edges to itself or its descendants.
fn graph(files: &[(String, String)]) -> BTreeMap<String, BTreeSet<String>> {
    let modules: BTreeSet<String> = files.iter().map(|(m, _)| m.clone()).collect();
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (m, code) in files {
        let entry = g.entry(m.clone()).or_default();
        for p in named_paths(m, code) {
            if let Some(target) = resolve(&p, &modules) {
                let own = target == *m || target.starts_with(&format!("{m}::")) || m.is_empty();
                if !own && !target.is_empty() {
                    entry.insert(target);
                }
            }
        }
    }
    g
}

/// Every cycle's modules (the strongly connected components with more than one module),
/// by Tarjan's algorithm.
fn cycles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct T<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let n = t.index.len();
        t.index.insert(v, n);
        t.low.insert(v, n);
        t.stack.push(v);
        t.on.insert(v);
        let g = t.g;
        for w in g.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

fn source_files(dir: &Path, root: &Path, out: &mut Vec<(String, String)>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            source_files(&p, root, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            let rel = p.strip_prefix(root).unwrap();
            if rel == Path::new("main.rs") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            out.push((module_of(rel), non_test_code(&text)));
        }
    }
}

/// The cycles of the crate as `a -> b -> … -> a` lines, for the failure message.
fn describe(g: &BTreeMap<String, BTreeSet<String>>, comps: &[Vec<String>]) -> String {
    comps
        .iter()
        .map(|c| {
            let set: BTreeSet<&String> = c.iter().collect();
            let edges: Vec<String> = c
                .iter()
                .flat_map(|a| {
                    g[a].iter()
                        .filter(|b| set.contains(b))
                        .map(move |b| format!("{a} -> {b}"))
                })
                .collect();
            format!("cycle {{{}}}: {}", c.join(", "), edges.join("; "))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_module_graph_has_no_cycle() {
    let root = crate::common::at("src");
    let mut files = Vec::new();
    source_files(&root, &root, &mut files);
    assert!(files.len() > 20, "read {} files", files.len());
    let g = graph(&files);
    // Not vacuous: the graph has the edges the layer map says.
    assert!(
        g["analysis::outcome"].contains("sim::runner"),
        "{:?}",
        g["analysis::outcome"]
    );
    let comps = cycles(&g);
    assert!(comps.is_empty(), "{}", describe(&g, &comps));
}

#[test]
fn the_cycle_check_finds_a_cycle_in_a_fixture_and_none_without_it() {
    let fixture = |extra: &str| {
        vec![
            (
                "".to_string(),
                "pub mod a; pub mod b; pub mod c;".to_string(),
            ),
            ("a".to_string(), "use crate::b::Thing;\n".to_string()),
            (
                "b".to_string(),
                format!("use crate::c::{{self, Other}};\n{extra}"),
            ),
            ("c".to_string(), "pub struct Other;\n".to_string()),
            ("c::inner".to_string(), "use super::Other;\n".to_string()),
        ]
    };
    let clean = graph(&fixture(""));
    assert_eq!(cycles(&clean), Vec::<Vec<String>>::new());
    // c::inner -> c (a child using its parent) is an edge, c -> c::inner is not.
    assert!(clean["c::inner"].contains("c"));
    let g = graph(&fixture("fn f() { crate::a::g(); }\n"));
    let comps = cycles(&g);
    assert_eq!(comps, vec![vec!["a".to_string(), "b".to_string()]]);
    assert!(describe(&g, &comps).contains("a -> b; b -> a"));
    // Test code may use anything.
    let tested: Vec<(String, String)> =
        fixture("#[cfg(test)]\nmod tests {\n    use crate::a::g;\n}\n")
            .into_iter()
            .map(|(m, code)| (m, non_test_code(&code)))
            .collect();
    let tested = graph(&tested);
    assert!(cycles(&tested).is_empty());
}

/// The layers in the order `src/lib.rs` states them (its `//! - [`name`]:` list), lowest
/// first.
fn stated_layers(lib_rs: &str) -> Vec<String> {
    lib_rs
        .lines()
        .filter_map(|l| l.strip_prefix("//! - [`"))
        .filter_map(|l| l.split_once("`]").map(|(name, _)| name.to_string()))
        .collect()
}

/// Every edge between top-level modules that goes against `layers` (to a later layer), or
/// leaves a module of no stated layer, as `from -> to` lines.
fn against_layers(g: &BTreeMap<String, BTreeSet<String>>, layers: &[String]) -> Vec<String> {
    let top = |m: &str| m.split("::").next().unwrap_or("").to_string();
    let rank = |m: &str| layers.iter().position(|l| *l == top(m));
    let mut bad = Vec::new();
    for (a, targets) in g {
        for b in targets {
            match (rank(a), rank(b)) {
                (Some(ra), Some(rb)) if rb <= ra => {}
                _ => bad.push(format!("{a} -> {b}")),
            }
        }
    }
    bad
}

#[test]
fn every_dependency_points_to_a_lower_layer_as_lib_rs_states() {
    let root = crate::common::at("src");
    let lib = std::fs::read_to_string(root.join("lib.rs")).unwrap();
    let layers = stated_layers(&lib);
    // The stated layers are exactly the crate's top-level modules.
    let mut declared: Vec<String> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("pub mod "))
        .map(|l| l.trim_end_matches(';').to_string())
        .collect();
    declared.sort();
    let mut stated = layers.clone();
    stated.sort();
    assert_eq!(
        stated, declared,
        "the layer list in src/lib.rs vs its `pub mod` lines"
    );
    let mut files = Vec::new();
    source_files(&root, &root, &mut files);
    let g = graph(&files);
    let bad = against_layers(&g, &layers);
    assert!(
        bad.is_empty(),
        "edges against the layer order {layers:?}:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_layer_check_finds_an_edge_against_the_order() {
    let lib = "//! - [`low`]: first.\n//! - [`high`]: second.\n";
    let layers = stated_layers(lib);
    assert_eq!(layers, ["low", "high"]);
    let files = |code: &str| {
        vec![
            ("low".to_string(), code.to_string()),
            ("high::x".to_string(), "use crate::low::A;\n".to_string()),
        ]
    };
    assert!(against_layers(&graph(&files("pub struct A;\n")), &layers).is_empty());
    let g = graph(&files("use crate::high::x::B;\n"));
    assert_eq!(against_layers(&g, &layers), ["low -> high::x"]);
}

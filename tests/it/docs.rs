//! The user docs against the code: the scenario reference documents exactly the keys the
//! scenario file types accept, the README stays short, every relative link leads to a file
//! and a heading, and nothing cites the unshipped shared reference folder.
//!
//! The accepted key set is derived from serde itself, not from a list kept by hand: every
//! scenario file type denies unknown fields, so a table holding only an unknown key
//! `zz_probe` is refused with "unknown field `zz_probe`, expected one of `a`, `b`, …",
//! naming every field the type accepts (renames honoured, since serde produced the list).
//! Each accepted field is then probed in turn with a table as its value, and the error says
//! what it is: another struct (recurse), a sequence (probe one element), an internally
//! tagged enum ("missing field `type`": probe an unknown variant to get the variants, then
//! each variant's fields), a map (the probe key is accepted: recurse under `NAME`), or a
//! value (a leaf key; a plain enum reads the table as a variant name and refuses `zz_probe`). Nothing but the probed key is in the file, so the probe's error is
//! the first one serde meets.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use crate::common::at;

#[derive(Clone, Debug)]
enum Seg {
    Field(String),
    Key,
    Elem,
    Variant(String),
}

/// The documented spelling of a path: fields joined by dots, map keys as `NAME`, sequence
/// elements as `[]`, a variant of a tagged enum as `(variant)`.
fn spell(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Field(f) => {
                if !s.is_empty() && !s.ends_with('(') {
                    s.push('.');
                }
                s.push_str(f);
            }
            Seg::Key => s.push_str(".NAME"),
            Seg::Elem => s.push_str("[]"),
            Seg::Variant(v) => s.push_str(&format!("({v})")),
        }
    }
    s
}

/// A TOML document holding `leaf` at `path` and nothing else.
fn build(path: &[Seg], leaf: toml::Value) -> toml::Value {
    let Some((first, rest)) = path.split_first() else {
        return leaf;
    };
    match first {
        Seg::Field(f) => toml::Value::Table([(f.clone(), build(rest, leaf))].into_iter().collect()),
        Seg::Key => toml::Value::Table([("NAME".into(), build(rest, leaf))].into_iter().collect()),
        Seg::Elem => toml::Value::Array(vec![build(rest, leaf)]),
        Seg::Variant(v) => {
            let mut inner = build(rest, leaf);
            match &mut inner {
                toml::Value::Table(t) => {
                    t.insert("type".into(), toml::Value::String(v.clone()));
                }
                _ => panic!("a variant holds a table"),
            }
            inner
        }
    }
}

fn probe_error(doc: toml::Value) -> Option<String> {
    let toml::Value::Table(table) = doc else {
        panic!("the document is a table")
    };
    svasim::scenario::resolve_table(Path::new("probe.toml"), table)
        .err()
        .map(|e| e.reason)
}

fn probe_table() -> toml::Value {
    toml::Value::Table(
        [("zz_probe".into(), toml::Value::Table(Default::default()))]
            .into_iter()
            .collect(),
    )
}

/// The backticked names in an "expected one of `a`, `b`" list (or "expected `a`").
fn expected_list(reason: &str) -> Vec<String> {
    let Some(i) = reason.find("expected") else {
        return vec![];
    };
    let tail = &reason[i..];
    let tail = tail.split(" in `").next().unwrap();
    tail.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// Shapes met at each path, for the tagged enums: a tagged enum met at more than one path
/// is one shared type (the profile) and is documented once, under `PROFILE`.
#[derive(Default)]
struct Keys {
    keys: BTreeSet<String>,
    enums: BTreeMap<Vec<String>, Vec<String>>,
}

fn explore(path: Vec<Seg>, keys: &mut Keys, depth: usize) {
    assert!(depth < 12, "probing too deep at {}", spell(&path));
    let reason = probe_error(build(&path, probe_table())).unwrap_or_default();
    if reason.starts_with("unknown field `zz_probe`") {
        for f in expected_list(&reason) {
            let mut p = path.clone();
            p.push(Seg::Field(f));
            explore(p, keys, depth + 1);
        }
    } else if reason.starts_with("missing field `type`") {
        let mut p = path.clone();
        p.push(Seg::Field("type".into()));
        let unknown = probe_error(build(&p, toml::Value::String("zz_probe".into())))
            .expect("an unknown variant is refused");
        let variants = expected_list(&unknown);
        assert!(!variants.is_empty(), "{}: {unknown}", spell(&path));
        keys.enums
            .entry(variants.clone())
            .or_default()
            .push(spell(&path));
        keys.keys.insert(spell(&p));
        for v in variants {
            let mut p = path.clone();
            p.push(Seg::Variant(v));
            explore(p, keys, depth + 1);
        }
    } else if reason.starts_with("invalid type: map, expected a sequence") {
        let mut p = path.clone();
        p.push(Seg::Elem);
        let before = keys.keys.len();
        explore(p, keys, depth + 1);
        if keys.keys.len() == before {
            keys.keys.insert(spell(&path));
        }
    } else if reason.starts_with("invalid type: map")
        || reason.starts_with("unknown variant `zz_probe`")
        || depth > 0 && path_is_map_of_leaves(&path)
    {
        keys.keys.insert(spell(&path));
    } else {
        // The probe key was accepted: a map whose keys are names, or an untyped value
        // (`toml::Value`) that accepts anything, which the next level cannot tell apart.
        let mut p = path.clone();
        p.push(Seg::Key);
        if probe_error(build(&p, probe_table())).unwrap_or_default() == reason {
            keys.keys.insert(spell(&path));
            return;
        }
        let before = keys.keys.len();
        explore(p, keys, depth + 1);
        if keys.keys.len() == before {
            keys.keys.insert(spell(&path));
        }
    }
}

/// A map of plain values (`to_rad = { elbow = … }`) or an untyped value accepts a table of
/// tables nowhere below: the probe's error names no field under it.
fn path_is_map_of_leaves(path: &[Seg]) -> bool {
    let mut p = path.to_vec();
    p.push(Seg::Key);
    let reason = probe_error(build(&p, probe_table())).unwrap_or_default();
    reason.starts_with("invalid type: map") && !reason.contains("sequence")
}

/// The accepted keys, with the shared tagged enum folded into `PROFILE`.
fn accepted_keys() -> BTreeSet<String> {
    let mut keys = Keys::default();
    explore(vec![], &mut keys, 0);
    let shared: Vec<String> = keys
        .enums
        .values()
        .filter(|paths| paths.len() > 1)
        .flatten()
        .cloned()
        .collect();
    let mut out = BTreeSet::new();
    for k in keys.keys {
        let folded = shared.iter().find_map(|p| {
            k.strip_prefix(p.as_str())
                .filter(|rest| rest.starts_with('(') || *rest == ".type")
                .map(|rest| format!("PROFILE{rest}"))
        });
        match folded {
            Some(f) => {
                out.insert(f);
            }
            None => {
                out.insert(k);
            }
        }
    }
    // An array of plain values is documented by its own name.
    let out: BTreeSet<String> = out
        .into_iter()
        .map(|k| k.strip_suffix("[]").map(str::to_string).unwrap_or(k))
        .collect();
    let mut out = out;
    {
        {}
    }
    for p in shared {
        out.insert(p);
    }
    out
}

/// Every key in the first cell of a table whose header's first cell is `key path` (the
/// page's full key index; its descriptive tables above use shorter table-relative names).
fn documented_keys(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut in_key_table = false;
    for line in text.lines() {
        let line = line.trim();
        if !line.starts_with('|') {
            in_key_table = false;
            continue;
        }
        let first = line
            .trim_matches('|')
            .split('|')
            .next()
            .unwrap_or("")
            .trim();
        if first == "key path" {
            in_key_table = true;
            continue;
        }
        if !in_key_table || first.starts_with("---") {
            continue;
        }
        let names: Vec<&str> = first.split('`').skip(1).step_by(2).collect();
        assert!(
            !names.is_empty(),
            "scenario reference: a key row without a key: {line}"
        );
        out.extend(names.into_iter().map(str::to_string));
    }
    out
}

#[test]
fn docs_scenario_reference_matches_the_scenario_types() {
    let accepted = accepted_keys();
    // The prober must see the well-known keys, or it proves nothing.
    for k in [
        "duration_s",
        "joints.NAME.actuator.sva.b1_nms_per_rad",
        "cuffs[].region",
        "PROFILE(step).at_s",
    ] {
        assert!(accepted.contains(k), "the probe missed {k}: {accepted:?}");
    }
    let text = std::fs::read_to_string(at("docs/scenario-reference.md")).unwrap();
    let documented = documented_keys(&text);
    let undocumented: Vec<_> = accepted.difference(&documented).collect();
    let unknown: Vec<_> = documented.difference(&accepted).collect();
    assert!(
        undocumented.is_empty(),
        "accepted but not in docs/scenario-reference.md: {undocumented:?}"
    );
    assert!(
        unknown.is_empty(),
        "in docs/scenario-reference.md but not accepted: {unknown:?}"
    );
}

#[test]
fn docs_readme_is_short() {
    let n = std::fs::metadata(at("README.md")).unwrap().len();
    assert!(
        n <= 10_240,
        "README.md is {n} bytes, over 10 KiB: move detail into docs/"
    );
}

#[test]
fn docs_nothing_cites_shared() {
    let mut hits = vec![];
    let mut stack = vec![
        at("src"),
        at("tests/it"),
        at("docs"),
        at("scenarios"),
        at("README.md"),
    ];
    while let Some(p) = stack.pop() {
        if p.is_dir() {
            stack.extend(std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().path()));
            continue;
        }
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !["rs", "md", "toml"].contains(&ext) {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        // Spelled in two halves so that this file does not cite it either.
        let needle = ["shared", "/"].concat();
        for (i, line) in text.lines().enumerate() {
            if line.contains(&needle) {
                hits.push(format!("{}:{}: {}", p.display(), i + 1, line.trim()));
            }
        }
    }
    assert!(
        hits.is_empty(),
        "cites the unshipped shared folder:\n{}",
        hits.join("\n")
    );
}

/// The field names the JSON schema types serialize (`pub name:` lines of their structs, a
/// `#[serde(rename = "…")]` applied, flattened maps left out).
fn schema_fields(source: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut rename: Option<String> = None;
    let mut flatten = false;
    for line in source.lines().map(str::trim) {
        if let Some(r) = line.strip_prefix("#[serde(rename = \"") {
            rename = r.split('"').next().map(String::from);
        }
        flatten |= line.starts_with("#[serde(flatten");
        if let Some(rest) = line.strip_prefix("pub ") {
            if let Some((name, _)) = rest.split_once(':') {
                if name.chars().all(|c| c.is_alphanumeric() || c == '_') && !flatten {
                    out.insert(rename.take().unwrap_or_else(|| name.to_string()));
                }
            }
            rename = None;
            flatten = false;
        }
    }
    out
}

#[test]
fn docs_schema_page_names_every_json_field() {
    let page = std::fs::read_to_string(at("docs/schema.md")).unwrap();
    let mut missing = Vec::new();
    for src in ["src/report/schema.rs", "src/hw/report.rs"] {
        let text = std::fs::read_to_string(at(src)).unwrap();
        // `Logged` is the run writer's tally, not a file's type.
        let text = text.split("pub struct Logged").next().unwrap().to_string()
            + text.split("impl RunSummary").nth(1).unwrap_or("");
        let fields = schema_fields(&text);
        assert!(fields.len() > 20, "{src}: read {} fields", fields.len());
        for f in fields {
            // `name`, or a path starting with it: `name.<joint>`, `name[]`.
            let named = ['`', '.', '[']
                .iter()
                .any(|end| page.contains(&format!("`{f}{end}")));
            if !named {
                missing.push(format!("{src}: {f}"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "fields not in docs/schema.md: {missing:?}"
    );
}

/// The anchor a heading gets on the forge that renders these pages (GitHub's rule):
/// lower case, every character but letters, digits, spaces, hyphens and underscores
/// dropped, spaces made hyphens.
fn heading_anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The lines of a Markdown page outside its fenced code blocks.
fn prose_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let mut fenced = false;
    text.lines().enumerate().filter(move |(_, l)| {
        if l.trim_start().starts_with("```") {
            fenced = !fenced;
            return false;
        }
        !fenced
    })
}

/// Every relative link in the README and docs/ leads somewhere: its file exists, and an
/// anchor into a Markdown page names one of that page's headings. A link is `](target)`
/// whose target has a `/`, a `.` or starts with `#` (the key tables' `[](reach)` is
/// notation, not a link).
#[test]
fn docs_relative_links_resolve_to_files_and_headings() {
    let mut pages = vec![at("README.md")];
    let mut stack = vec![at("docs")];
    while let Some(p) = stack.pop() {
        if p.is_dir() {
            stack.extend(std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().path()));
        } else if p.extension().is_some_and(|e| e == "md") {
            pages.push(p);
        }
    }
    let anchors = |page: &Path| -> BTreeSet<String> {
        let text = std::fs::read_to_string(page).unwrap();
        prose_lines(&text)
            .filter_map(|(_, l)| l.strip_prefix('#'))
            .map(|h| heading_anchor(h.trim_start_matches('#')))
            .collect()
    };
    let mut bad = vec![];
    let mut checked = 0;
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for (i, line) in prose_lines(&text) {
            for piece in line.split("](").skip(1) {
                let Some(target) = piece.split([')', ' ']).next() else {
                    continue;
                };
                let local = !target.contains("://") && !target.starts_with("mailto:");
                if !local || !(target.contains(['/', '.']) || target.starts_with('#')) {
                    continue;
                }
                let (file, anchor) = target.split_once('#').unwrap_or((target, ""));
                let dest = if file.is_empty() {
                    page.clone()
                } else {
                    page.parent().unwrap().join(file)
                };
                checked += 1;
                let why = if !dest.exists() {
                    "no such file"
                } else if !anchor.is_empty()
                    && dest.extension().is_some_and(|e| e == "md")
                    && !anchors(&dest).contains(anchor)
                {
                    "no such heading"
                } else {
                    continue;
                };
                bad.push(format!("{}:{}: {target}: {why}", page.display(), i + 1));
            }
        }
    }
    println!("{checked} relative links in {} pages", pages.len());
    assert!(checked > 100, "the scan found the links: {checked}");
    assert!(bad.is_empty(), "broken links:\n{}", bad.join("\n"));
}

//! The library's import graph, read from the code: no module imports a layer above its own,
//! and no files import each other in a circle (a file may use its parent module's front,
//! which re-exports its children). The architecture guide shows the graph this test draws;
//! it fails when the two differ, and prints the graph to paste.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers of `src/`, lowest first: a module may import only modules of lower layers.
const LAYERS: &[&[&str]] = &[
    &["error", "stats"],
    &["names", "model"],
    &["integrate", "control", "provenance"],
    &["style", "problem", "summary"],
    &["observe", "plot", "config"],
    &["record"],
    &["run"],
    &["study"],
    &["cli"],
];

type Module = Vec<String>;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every file of the library by its module path (`run::driver`; the crate root is empty).
fn files() -> BTreeMap<Module, PathBuf> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                if p.file_name().unwrap() != "bin" {
                    stack.push(p);
                }
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs") {
                continue;
            }
            let rel = p.strip_prefix(root()).unwrap().with_extension("");
            let mut parts: Module = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect();
            if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
                parts.pop();
            }
            out.insert(parts, p);
        }
    }
    out
}

/// The code of a file without its comments, its string literals and its unit tests.
fn code(p: &Path) -> String {
    let text = std::fs::read_to_string(p).unwrap();
    let text = text.split("#[cfg(test)]\nmod tests").next().unwrap();
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let line = line.split("//").next().unwrap();
        let mut in_str = false;
        let mut prev = ' ';
        for ch in line.chars() {
            if ch == '"' && prev != '\\' {
                in_str = !in_str;
            } else if !in_str {
                out.push(ch);
            }
            prev = ch;
        }
        out.push('\n');
    }
    out
}

/// `a::{b, c::{d, e}}` as `a::b`, `a::c::d`, `a::c::e`.
fn expand(tree: &str) -> Vec<String> {
    let Some(open) = tree.find('{') else {
        return vec![tree.to_string()];
    };
    let (prefix, inner) = (&tree[..open], &tree[open + 1..tree.rfind('}').unwrap()]);
    let mut parts = vec![String::new()];
    let mut depth = 0;
    for ch in inner.chars() {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(String::new());
                continue;
            }
            _ => {}
        }
        parts.last_mut().unwrap().push(ch);
    }
    parts
        .iter()
        .filter(|p| !p.is_empty())
        .flat_map(|p| expand(p).into_iter().map(move |x| format!("{prefix}{x}")))
        .collect()
}

/// The paths a file names: its `use` trees and every `crate::…` / `super::…` path in its code.
fn paths(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let squeezed: String = code.split_whitespace().collect::<Vec<_>>().join(" ");
    // Each `use` item: the word `use` where an item starts (after `;`, a brace, an
    // attribute or a visibility), its tree up to the `;`.
    for (i, _) in squeezed.match_indices("use ") {
        let before = squeezed[..i].trim_end();
        let before = before
            .strip_suffix("pub(crate)")
            .or_else(|| before.strip_suffix("pub(super)"))
            .or_else(|| before.strip_suffix("pub"))
            .unwrap_or(before)
            .trim_end();
        let starts_item = before.is_empty() || before.ends_with([';', '{', '}', ']']);
        if !starts_item {
            continue;
        }
        if let Some(tree) = squeezed[i + 4..].split(';').next() {
            let tree: String = tree.chars().filter(|c| !c.is_whitespace()).collect();
            out.extend(expand(&tree));
        }
    }
    let bytes = code.as_bytes();
    for start in ["crate::", "super::"] {
        for (i, _) in code.match_indices(start) {
            if i > 0 && (bytes[i - 1].is_ascii_alphanumeric() || b"_:$".contains(&bytes[i - 1])) {
                continue;
            }
            let end = code[i..]
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == ':'))
                .map_or(code.len(), |e| i + e);
            out.push(code[i..end].to_string());
        }
    }
    out
}

/// Edges file → file: each path a file names, resolved to the module file it goes through.
fn graph() -> BTreeMap<Module, BTreeSet<Module>> {
    let files = files();
    let mut edges: BTreeMap<Module, BTreeSet<Module>> = BTreeMap::new();
    for (module, path) in &files {
        let is_front = path
            .file_name()
            .is_some_and(|n| n == "mod.rs" || n == "lib.rs");
        let set = edges.entry(module.clone()).or_default();
        for p in paths(&code(path)) {
            let p = p.split(" as ").next().unwrap();
            let segs: Vec<&str> = p.split("::").filter(|s| !s.is_empty()).collect();
            let target: Module = match segs.first() {
                Some(&"crate") => segs[1..].iter().map(|s| s.to_string()).collect(),
                Some(&"super") => {
                    let mut base = module.clone();
                    let ups = segs.iter().take_while(|s| **s == "super").count();
                    for _ in 0..ups {
                        base.pop();
                    }
                    base.extend(segs[ups..].iter().map(|s| s.to_string()));
                    base
                }
                Some(&"self") => {
                    let mut base = module.clone();
                    base.extend(segs[1..].iter().map(|s| s.to_string()));
                    base
                }
                // A child named from its parent's front (`pub use driver::Driver`).
                Some(first)
                    if is_front && {
                        let mut child = module.clone();
                        child.push(first.to_string());
                        files.contains_key(&child)
                    } =>
                {
                    let mut base = module.clone();
                    base.extend(segs.iter().map(|s| s.to_string()));
                    base
                }
                _ => continue,
            };
            // The longest prefix that is a file.
            let file = (0..=target.len())
                .rev()
                .map(|k| target[..k].to_vec())
                .find(|m| files.contains_key(m))
                .unwrap_or_default();
            if !file.is_empty() && &file != module {
                set.insert(file);
            }
        }
    }
    edges
}

fn name(m: &Module) -> String {
    m.join("::")
}

/// The circles of a graph (its strongly connected components of more than one node).
fn circles(edges: &BTreeMap<Module, BTreeSet<Module>>) -> Vec<Vec<String>> {
    // Each node's reach, by repeated search: the graph has ~80 nodes.
    let reach = |from: &Module| {
        let mut seen = BTreeSet::new();
        let mut todo = vec![from.clone()];
        while let Some(m) = todo.pop() {
            for n in edges.get(&m).into_iter().flatten() {
                if seen.insert(n.clone()) {
                    todo.push(n.clone());
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&Module, BTreeSet<Module>> =
        edges.keys().map(|m| (m, reach(m))).collect();
    let mut out: BTreeSet<Vec<String>> = BTreeSet::new();
    for (m, r) in &reaches {
        if !r.contains(*m) {
            continue;
        }
        let mut circle: Vec<String> = r
            .iter()
            .filter(|n| reaches.get(n).is_some_and(|back| back.contains(*m)))
            .map(name)
            .collect();
        circle.sort();
        out.insert(circle);
    }
    out.into_iter().collect()
}

/// The graph of the layers' modules (`run -> config`), as the guide shows it.
fn top_level(edges: &BTreeMap<Module, BTreeSet<Module>>) -> BTreeMap<String, BTreeSet<String>> {
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (a, bs) in edges {
        let Some(ta) = a.first() else { continue };
        for b in bs {
            match b.first() {
                Some(tb) if tb != ta => {
                    out.entry(ta.clone()).or_default().insert(tb.clone());
                }
                _ => {}
            }
        }
        out.entry(ta.clone()).or_default();
    }
    out
}

/// The graph as a mermaid flowchart, its transitive reduction (an import that a longer path
/// of imports implies is left out), top layer first.
fn mermaid(top: &BTreeMap<String, BTreeSet<String>>) -> String {
    let reaches = |from: &str, to: &str, skip: &str| {
        let mut todo: Vec<&str> = top[from]
            .iter()
            .map(String::as_str)
            .filter(|n| *n != skip)
            .collect();
        let mut seen = BTreeSet::new();
        while let Some(m) = todo.pop() {
            if m == to {
                return true;
            }
            if seen.insert(m) {
                todo.extend(top.get(m).into_iter().flatten().map(String::as_str));
            }
        }
        false
    };
    let mut s = String::from("```mermaid\nflowchart TD\n");
    for layer in LAYERS.iter().rev() {
        for m in *layer {
            for to in top.get(*m).into_iter().flatten() {
                if !reaches(m, to, to) {
                    s.push_str(&format!("    {m} --> {to}\n"));
                }
            }
        }
    }
    s.push_str("```\n");
    s
}

#[test]
fn no_module_imports_a_layer_above_its_own() {
    let top = top_level(&graph());
    let layer = |m: &str| LAYERS.iter().position(|l| l.contains(&m));
    for m in top.keys() {
        assert!(
            layer(m).is_some(),
            "module {m} is in no layer of LAYERS: place it"
        );
    }
    let mut wrong = Vec::new();
    for (a, bs) in &top {
        for b in bs {
            if layer(b) >= layer(a) {
                wrong.push(format!("{a} -> {b}"));
            }
        }
    }
    assert!(wrong.is_empty(), "imports of a layer not below: {wrong:?}");
}

#[test]
fn no_files_import_each_other_in_a_circle() {
    let mut edges = graph();
    // A file may use its parent's (or an ancestor's) front, which re-exports its children.
    for (a, bs) in edges.iter_mut() {
        bs.retain(|b| !(b.len() < a.len() && a.starts_with(b)));
    }
    assert_eq!(circles(&edges), Vec::<Vec<String>>::new());
    // The graph has its edges: this test reads the code it checks.
    let total: usize = edges.values().map(BTreeSet::len).sum();
    assert!(total > 100, "only {total} imports found");
    let events = vec![
        "run".to_string(),
        "driver".to_string(),
        "events".to_string(),
    ];
    assert!(edges[&events].contains(&vec!["problem".to_string()]));
}

#[test]
fn the_architecture_guide_shows_the_graph_the_code_has() {
    let guide = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/guide/architecture.md"),
    )
    .unwrap();
    let drawn = mermaid(&top_level(&graph()));
    assert!(
        guide.contains(&drawn),
        "docs/guide/architecture.md should show the import graph:\n{drawn}"
    );
}

#[test]
fn the_path_reader_expands_use_trees() {
    assert_eq!(
        expand("crate::run::{driver::{Driver,Flow},Limits}"),
        [
            "crate::run::driver::Driver",
            "crate::run::driver::Flow",
            "crate::run::Limits"
        ]
    );
    let found = paths("use super::{a, b::c};\nlet x = crate::model::Vec2::default();\n");
    assert!(found.contains(&"super::b::c".to_string()), "{found:?}");
    assert!(found.contains(&"crate::model::Vec2::default".to_string()));
}

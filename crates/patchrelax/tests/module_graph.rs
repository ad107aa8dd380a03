//! The core's source layout: its files import one another without a circle (each file's non-test code, by the
//! `crate::` paths it names), so the talk's files can be read bottom-up, stencil → decal → weights → frame →
//! displacement, with the stabilisations, the plan and the loops above them.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Module path (`stabilise::spokes`) → source text without comments and without its `#[cfg(test)]` module.
fn modules() -> BTreeMap<String, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out = BTreeMap::new();
    let mut stack = vec![root.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = path.strip_prefix(&root).unwrap().with_extension("");
            let mut name: Vec<String> = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
            if name.last().is_some_and(|l| l == "mod") {
                name.pop();
            }
            if name == ["lib"] {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let code = text.find("#[cfg(test)]").map_or(text.as_str(), |i| &text[..i]);
            let code: String = code.lines().map(|l| l.find("//").map_or(l, |i| &l[..i])).collect::<Vec<_>>().join("\n");
            out.insert(name.join("::"), code);
        }
    }
    out
}

/// The modules named by `crate::a::b…` paths in `code` (also inside `use crate::{a, b::c}` groups), resolved to the
/// longest known module prefix, and `super::x` siblings of a submodule.
fn imports(name: &str, code: &str, known: &BTreeSet<String>) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let resolve = |path: &str, found: &mut BTreeSet<String>| {
        let parts: Vec<&str> = path.split("::").map(str::trim).filter(|p| !p.is_empty()).collect();
        for n in (1..=parts.len()).rev() {
            let candidate = parts[..n].join("::");
            if known.contains(&candidate) {
                if candidate != name && !name.starts_with(&format!("{candidate}::")) {
                    found.insert(candidate);
                }
                return;
            }
        }
    };
    let ident = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == ':';
    for (prefix, base) in
        [("crate::", String::new()), ("super::", name.rsplit_once("::").map_or(String::new(), |p| p.0.to_string()))]
    {
        let mut rest = code;
        while let Some(i) = rest.find(prefix) {
            let after = &rest[i + prefix.len()..];
            let with_base = |p: &str| if base.is_empty() { p.to_string() } else { format!("{base}::{p}") };
            if let Some(group) = after.strip_prefix('{') {
                let end = group.find("};").unwrap_or(group.len());
                for item in group[..end].split(',') {
                    let item: String = item.trim().chars().take_while(|&c| ident(c)).collect();
                    resolve(&with_base(&item), &mut found);
                }
            } else {
                let path: String = after.chars().take_while(|&c| ident(c)).collect();
                resolve(&with_base(&path), &mut found);
            }
            rest = after;
        }
    }
    found
}

#[test]
fn the_cores_files_import_one_another_without_a_circle() {
    let modules = modules();
    let known: BTreeSet<String> = modules.keys().cloned().collect();
    let graph: BTreeMap<&str, BTreeSet<String>> =
        modules.iter().map(|(name, code)| (name.as_str(), imports(name, code, &known))).collect();
    // The scan sees real edges: the loop imports the displacement, the displacement the stencils.
    assert!(graph["reference"].contains("update") && graph["displacement"].contains("stencil"), "{graph:?}");
    // Depth-first search for a back edge; report the circle it closes.
    fn visit<'a>(
        v: &'a str,
        graph: &'a BTreeMap<&'a str, BTreeSet<String>>,
        state: &mut BTreeMap<&'a str, u8>,
        path: &mut Vec<&'a str>,
    ) -> Option<Vec<String>> {
        state.insert(v, 1);
        path.push(v);
        for w in &graph[v] {
            match state.get(w.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = path.iter().position(|p| p == w).unwrap();
                    let mut circle: Vec<String> = path[start..].iter().map(|s| s.to_string()).collect();
                    circle.push(w.clone());
                    return Some(circle);
                }
                0 => {
                    let w = graph.get_key_value(w.as_str()).unwrap().0;
                    if let Some(c) = visit(w, graph, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(v, 2);
        None
    }
    let mut state = BTreeMap::new();
    for &v in graph.keys() {
        if state.get(v).copied().unwrap_or(0) == 0 {
            let circle = visit(v, &graph, &mut state, &mut Vec::new());
            assert!(circle.is_none(), "the core's imports form a circle: {}", circle.unwrap().join(" → "));
        }
    }
}

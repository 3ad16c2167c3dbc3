//! The layering of src/ (`ngdf::LAYERS`): no module uses one of a higher layer, no two
//! modules use each other, and inside a folder no two files (or subfolders) use each other in a
//! circle. Read from the sources' `crate::` and `super::` paths, outside comments and tests.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// A file's module path below src/ (`model/net/ngdf.rs` -> ["model", "net", "ngdf"]; `mod.rs` names its folder).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" && stem != "main" {
        parts.push(stem.to_string());
    }
    parts
}

/// The code of a file that the library builds: comments dropped, and the test module (from
/// its `#[cfg(test)]` on) cut.
fn code(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]") {
            break;
        }
        if t.starts_with("//") {
            continue;
        }
        out.push(line.split("//").next().unwrap_or("").to_string());
    }
    out
}

/// The module paths a line names: `crate::a::b` -> [a, b], and `super::x` resolved against
/// `module` (a file's module).
fn targets(line: &str, module: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes = line.as_bytes();
    // A file's `super` is its folder's module, as a mod.rs's is the folder above its own.
    let parent = module[..module.len().saturating_sub(1)].to_vec();
    for (prefix, base) in [("crate::", Vec::new()), ("super::", parent)] {
        let mut from = 0;
        while let Some(i) = line[from..].find(prefix) {
            let at = from + i;
            from = at + prefix.len();
            if at > 0
                && (bytes[at - 1].is_ascii_alphanumeric() || bytes[at - 1] == b'_' || bytes[at - 1] == b':')
            {
                continue;
            }
            let rest: String = line[from..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == ':')
                .collect();
            let mut path = base.clone();
            path.extend(rest.split("::").filter(|s| !s.is_empty() && *s != "super").map(str::to_string));
            out.push(path);
        }
    }
    out
}

struct Graph {
    /// (from module, to module) -> the first place it is used.
    edges: BTreeMap<(Vec<String>, Vec<String>), String>,
    /// Every module that is a file or a folder.
    modules: BTreeSet<Vec<String>>,
}

fn graph() -> Graph {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut modules = BTreeSet::new();
    for f in &files {
        let m = module_of(&src, f);
        for k in 1..=m.len() {
            modules.insert(m[..k].to_vec());
        }
    }
    let mut edges = BTreeMap::new();
    for f in &files {
        let module = module_of(&src, f);
        if module.first().is_some_and(|m| m == "cli") || module.is_empty() {
            continue; // the binary's front end: above every layer, and `crate::` is the binary there
        }
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in code(&text).iter().enumerate() {
            for t in targets(line, &module) {
                // The longest prefix of the path that is a module.
                let Some(k) = (1..=t.len()).rev().find(|&k| modules.contains(&t[..k])) else { continue };
                let place = format!("{}:{}", f.strip_prefix(&src).unwrap().display(), n + 1);
                edges.entry((module.clone(), t[..k].to_vec())).or_insert(place);
            }
        }
    }
    Graph { edges, modules }
}

#[test]
fn no_module_uses_a_higher_layer_and_no_two_top_modules_use_each_other() {
    let layer_of = |m: &str| ngdf::LAYERS.iter().position(|l| l.contains(&m));
    let g = graph();
    let mut faults = Vec::new();
    for top in g.modules.iter().filter(|m| m.len() == 1) {
        if layer_of(&top[0]).is_none() {
            faults.push(format!("src/{} is in no layer of ngdf::LAYERS", top[0]));
        }
    }
    let mut top_edges = BTreeMap::new();
    for ((a, b), place) in &g.edges {
        if a[0] != b[0] {
            top_edges.entry((a[0].clone(), b[0].clone())).or_insert(place.clone());
        }
    }
    for ((a, b), place) in &top_edges {
        let (la, lb) = (layer_of(a), layer_of(b));
        if let (Some(la), Some(lb)) = (la, lb) {
            if lb > la {
                faults.push(format!("{a} (L{la}) uses {b} (L{lb}), a higher layer, at {place}"));
            } else if la == lb && a < b && top_edges.contains_key(&(b.clone(), a.clone())) {
                faults.push(format!(
                    "{a} and {b} use each other, at {place} and {}",
                    top_edges[&(b.clone(), a.clone())]
                ));
            }
        }
    }
    assert!(faults.is_empty(), "layer faults:\n{}", faults.join("\n"));
}

#[test]
fn no_files_of_a_folder_use_each_other_in_a_circle() {
    let g = graph();
    // Per folder: its children (files or subfolders) and the arrows between them.
    let mut by_parent: BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for (a, b) in g.edges.keys() {
        let common = a.iter().zip(b).take_while(|(x, y)| x == y).count();
        if common < a.len() && common < b.len() {
            by_parent
                .entry(a[..common].to_vec())
                .or_default()
                .entry(a[common].clone())
                .or_default()
                .insert(b[common].clone());
        }
    }
    let mut circles = Vec::new();
    for (parent, arrows) in &by_parent {
        // Depth-first search for a back edge.
        fn visit(
            n: &str,
            arrows: &BTreeMap<String, BTreeSet<String>>,
            state: &mut BTreeMap<String, u8>,
            stack: &mut Vec<String>,
        ) -> Option<Vec<String>> {
            state.insert(n.to_string(), 1);
            stack.push(n.to_string());
            for m in arrows.get(n).into_iter().flatten() {
                match state.get(m.as_str()).copied().unwrap_or(0) {
                    1 => {
                        let i = stack.iter().position(|s| s == m).unwrap();
                        let mut c = stack[i..].to_vec();
                        c.push(m.clone());
                        return Some(c);
                    }
                    0 => {
                        if let Some(c) = visit(m, arrows, state, stack) {
                            return Some(c);
                        }
                    }
                    _ => {}
                }
            }
            stack.pop();
            state.insert(n.to_string(), 2);
            None
        }
        let mut state = BTreeMap::new();
        for n in arrows.keys() {
            if state.get(n.as_str()).copied().unwrap_or(0) == 0
                && let Some(c) = visit(n, arrows, &mut state, &mut Vec::new())
            {
                // One circle a folder (the search stops at it).
                circles.push(format!("src/{}: {}", parent.join("/"), c.join(" -> ")));
                break;
            }
        }
    }
    assert!(circles.is_empty(), "import circles:\n{}", circles.join("\n"));
}

#[test]
fn the_layer_reader_sees_arrows_that_exist() {
    // The reader is not blind: eval uses plan, and plan uses geometry.
    let g = graph();
    let has = |a: &str, b: &str| g.edges.keys().any(|(x, y)| x[0] == a && y[0] == b);
    assert!(has("eval", "plan") && has("plan", "geometry") && has("model", "io"));
}

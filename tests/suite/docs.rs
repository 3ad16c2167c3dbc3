//! The documents a reader opens first stay true: every path and link in the README, `docs/`,
//! `experiments/README.md` and the committed results names a file of the repository, none
//! points at a document the repository does not hold, and the README's library example is
//! the example the build compiles.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The markdown files a reader is sent to.
fn documents() -> Vec<PathBuf> {
    let r = root();
    let mut docs = vec![r.join("README.md"), r.join("experiments/README.md")];
    for dir in ["docs", "experiments/results"] {
        let mut md: Vec<PathBuf> = std::fs::read_dir(r.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "md"))
            .collect();
        md.sort();
        docs.extend(md);
    }
    docs
}

/// The top-level folders whose paths a document may name.
const TOP: [&str; 13] = [
    "src/",
    "docs/",
    "experiments/",
    "scripts/",
    "tools/",
    "tests/",
    "benches/",
    "notebooks/",
    "examples/",
    "mjcf/",
    "urdf/",
    "fuzz/",
    ".ci/",
];

/// Every repository path a document names: in backticks, or as a relative link target; paths
/// that name a pattern (`*`, `<...>`, `{...}`, `...`) or a run's output are not files.
fn named_paths(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut candidates: Vec<&str> = text.split('`').skip(1).step_by(2).collect();
    for part in text.split("](").skip(1) {
        if let Some(end) = part.find(')') {
            candidates.push(&part[..end]);
        }
    }
    for c in candidates {
        for word in c.split_whitespace() {
            let w = word.trim_matches(|ch: char| ",;:.()'\"".contains(ch));
            let w = w.strip_suffix("'s").unwrap_or(w);
            let w = w.split('#').next().unwrap_or("");
            if w.contains("://") || w.is_empty() {
                continue;
            }
            if !TOP.iter().any(|t| w.starts_with(t)) {
                continue;
            }
            if ["*", "<", "{", "...", "NAME", "CONFIG", "PROGRAM"].iter().any(|p| w.contains(p)) {
                continue;
            }
            out.push(w.to_string());
        }
    }
    out
}

#[test]
fn every_path_a_document_names_is_in_the_repository() {
    let r = root();
    let mut missing = Vec::new();
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        let base = doc.parent().unwrap();
        for p in named_paths(&text) {
            // Relative to the repository's root, or (a link) to the document's folder.
            if !r.join(&p).exists() && !base.join(&p).exists() {
                missing.push(format!("{}: {p}", doc.strip_prefix(&r).unwrap().display()));
            }
        }
        for part in text.split("](").skip(1) {
            let target = part.split(')').next().unwrap_or("").split('#').next().unwrap_or("");
            if target.is_empty() || target.contains("://") {
                continue;
            }
            if !base.join(target).exists() {
                missing.push(format!("{}: link {target}", doc.strip_prefix(&r).unwrap().display()));
            }
        }
    }
    assert!(missing.is_empty(), "{} dangling references:\n{}", missing.len(), missing.join("\n"));
}

#[test]
fn no_document_cites_a_file_the_repository_does_not_hold() {
    // Markdown names in capitals (the original's design notes were such files) and issue
    // numbers of a tracker the reader cannot open.
    let r = root();
    let mut found = Vec::new();
    for doc in documents().iter().filter(|d| !d.starts_with(r.join("experiments/results"))) {
        let text = std::fs::read_to_string(doc).unwrap();
        for word in text.split(|c: char| c.is_whitespace() || "`()[],;:'\"".contains(c)) {
            let w = word.trim_end_matches('.');
            let is_caps_md = w.ends_with(".md")
                && w.len() > 3
                && w[..w.len() - 3].chars().all(|c| c.is_ascii_uppercase() || c == '-' || c == '_');
            if is_caps_md && !r.join(w).exists() {
                found.push(format!("{}: {w}", doc.strip_prefix(&r).unwrap().display()));
            }
        }
        let lower = text.to_lowercase();
        for (i, _) in lower.match_indices("issue ") {
            if lower[i + 6..].starts_with(|c: char| c.is_ascii_digit()) {
                found.push(format!("{}: {}", doc.strip_prefix(&r).unwrap().display(), &text[i..i + 8]));
            }
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}

#[test]
fn the_readmes_library_example_is_the_example_the_build_compiles() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme.find("```rust\n").expect("the README has a Rust example") + "```rust\n".len();
    let block = &readme[start..start + readme[start..].find("```").unwrap()];
    let example = std::fs::read_to_string(root().join("examples/plan_from_cloud.rs")).unwrap();
    let body: Vec<&str> = example.lines().map(|l| l.strip_prefix("    ").unwrap_or(l)).collect();
    let lines: Vec<&str> = block.lines().collect();
    assert!(lines.len() > 5, "{block}");
    assert!(
        body.windows(lines.len()).any(|w| w == lines.as_slice()),
        "the README's block is not a run of examples/plan_from_cloud.rs's lines:\n{block}"
    );
    assert!(Path::new(&root().join("examples/plan_from_cloud.rs")).is_file());
}

//! The docs name files that exist: every repository path that README.md, docs/*.md,
//! python/README.md or pkg-config/README.md writes in backticks or links to (`src/…`, `www/…`,
//! `tests/…`, `python/…`, `pkg-config/…`, `docs/…`) is a file or folder of the tree, so
//! "where a change goes" cannot send a reader to a file that moved.

use std::fs;
use std::path::Path;

const ROOTS: [&str; 6] = ["src/", "www/", "tests/", "python/", "pkg-config/", "docs/"];

/// The repository paths `text` names: backticked spans and link targets that start with one of
/// `ROOTS`, cut at the first character a path does not have (`src/env/car.rs:12` → the file).
fn named_paths(text: &str) -> Vec<String> {
    // Fenced blocks hold commands, not references; their three backticks would also upset the
    // pairing of inline spans.
    let prose: String = text.split("```").step_by(2).collect::<Vec<_>>().join("\n");
    let text = prose.as_str();
    let mut out = Vec::new();
    let mut candidates: Vec<&str> = text.split('`').skip(1).step_by(2).collect();
    candidates.extend(text.split("](").skip(1).filter_map(|s| s.split(')').next()));
    for c in candidates {
        let c = c.trim();
        if !ROOTS.iter().any(|r| c.starts_with(r)) {
            continue;
        }
        let path: String = c
            .chars()
            .take_while(|&ch| ch.is_ascii_alphanumeric() || "_-./".contains(ch))
            .collect();
        // A glob or a pattern (`tests/*.rs`, `docs/runs/<method>-seed<N>…`) names no one file.
        if c[path.len()..].starts_with(['*', '<', '{']) {
            continue;
        }
        out.push(path.trim_end_matches('.').to_string());
    }
    out
}

fn docs(root: &Path) -> Vec<std::path::PathBuf> {
    let mut files = vec![
        root.join("README.md"),
        root.join("python/README.md"),
        root.join("pkg-config/README.md"),
    ];
    for entry in fs::read_dir(root.join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            files.push(path);
        }
    }
    files
}

#[test]
fn every_path_the_docs_name_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut missing = Vec::new();
    let mut checked = 0;
    for doc in docs(root) {
        let text = fs::read_to_string(&doc).unwrap();
        for path in named_paths(&text) {
            // Built or written by a command, not kept in the tree.
            if ["www/pkg"].iter().any(|p| path.starts_with(p)) {
                continue;
            }
            // A link from inside docs/ is relative to docs/.
            let relative = doc.parent().unwrap().join(&path);
            checked += 1;
            if !root.join(&path).exists() && !relative.exists() {
                missing.push(format!(
                    "{}: {path}",
                    doc.strip_prefix(root).unwrap().display()
                ));
            }
        }
    }
    assert!(
        checked > 50,
        "the docs name {checked} paths: the scan is broken"
    );
    assert!(
        missing.is_empty(),
        "the docs name paths that do not exist:\n{}",
        missing.join("\n")
    );
}

#[test]
fn the_scan_reads_backticks_and_links_and_skips_patterns() {
    let text = "see `src/env/car.rs:12`, [guide](docs/cli.md#x), `tests/*.rs`, `cargo test` and \
                `docs/runs/<method>-seed<N>.json`.";
    assert_eq!(
        named_paths(text),
        [
            "src/env/car.rs:12".split(':').next().unwrap(),
            "docs/cli.md"
        ]
    );
}

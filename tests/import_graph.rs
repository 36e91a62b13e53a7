//! The import rule of docs/design.md, checked on the source: no import circle between the crate's
//! top-level modules, and none between the files of one module. It reads every `crate::`,
//! `super::` and `self::` path in `src/` (in `use` lines and in code, brace groups expanded),
//! resolves each to the file that defines what it names (following `pub use` re-exports) and
//! looks for a cycle in both graphs. `mod x;` declares a file, it does not import it. Test code
//! (inline `mod tests { … }` and `tests.rs` files) is left out: a test may use its whole module.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Edges from each node to the nodes it imports.
type Graph<N> = BTreeMap<N, BTreeSet<N>>;

/// A crate's files by module path (`["env", "raster"]` is `src/env/raster.rs`).
struct Crate {
    files: BTreeMap<Vec<String>, PathBuf>,
    /// Per module: the names it re-exports (`pub use`) and the absolute path each stands for.
    reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>>,
    /// Per module: every absolute path its code names.
    refs: BTreeMap<Vec<String>, Vec<Vec<String>>>,
}

fn module_path(root: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(root).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if !matches!(stem, "mod" | "lib" | "main") {
        parts.push(stem.to_string());
    }
    parts
}

fn rust_files(dir: &Path, skip: Option<&Path>, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if Some(path.as_path()) == skip {
            continue;
        }
        if path.is_dir() {
            rust_files(&path, skip, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The source without comments, string and char literals (their contents could look like paths).
fn code_only(src: &str) -> String {
    let b = src.as_bytes();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                let mut depth = 0;
                while i < b.len() {
                    if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
                        depth += 1;
                        i += 2;
                    } else if b[i] == b'*' && b.get(i + 1) == Some(&b'/') {
                        depth -= 1;
                        i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        i += 1;
                    }
                }
            }
            b'r' if matches!(b.get(i + 1), Some(b'"') | Some(b'#'))
                && (i == 0 || !is_ident(b[i - 1])) =>
            {
                let mut j = i + 1;
                let mut hashes = 0;
                while b.get(j) == Some(&b'#') {
                    hashes += 1;
                    j += 1;
                }
                if b.get(j) != Some(&b'"') {
                    out.push('r');
                    i += 1;
                    continue;
                }
                j += 1;
                loop {
                    if j >= b.len() {
                        break;
                    }
                    if b[j] == b'"'
                        && b[j + 1..]
                            .iter()
                            .take(hashes)
                            .filter(|&&c| c == b'#')
                            .count()
                            == hashes
                    {
                        j += 1 + hashes;
                        break;
                    }
                    j += 1;
                }
                out.push_str("\"\"");
                i = j;
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                out.push_str("\"\"");
            }
            b'\'' if b.get(i + 2) == Some(&b'\'') || b.get(i + 1) == Some(&b'\\') => {
                // A char literal ('x', '\n', '\u{..}'); a lifetime has no closing quote.
                let mut j = i + 1;
                while j < b.len() && b[j] != b'\'' {
                    j += if b[j] == b'\\' { 2 } else { 1 };
                }
                out.push_str("' '");
                i = j + 1;
            }
            c => {
                out.push(c as char);
                i += 1;
            }
        }
    }
    out
}

fn is_ident(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

struct Scanner<'a> {
    b: &'a [u8],
    i: usize,
}

impl Scanner<'_> {
    fn skip_ws(&mut self) {
        while self.i < self.b.len() && self.b[self.i].is_ascii_whitespace() {
            self.i += 1;
        }
    }
    fn ident(&mut self) -> Option<String> {
        self.skip_ws();
        let start = self.i;
        while self.i < self.b.len() && is_ident(self.b[self.i]) {
            self.i += 1;
        }
        (self.i > start).then(|| String::from_utf8_lossy(&self.b[start..self.i]).into_owned())
    }
    fn eat(&mut self, s: &str) -> bool {
        self.skip_ws();
        if self.b[self.i..].starts_with(s.as_bytes()) {
            self.i += s.len();
            true
        } else {
            false
        }
    }
    /// A path tree from here (`a::b::{c, d::e as f, *}`): every path it names, as (segments, alias).
    fn tree(&mut self, prefix: &[String], out: &mut Vec<(Vec<String>, Option<String>)>) {
        let mut path = prefix.to_vec();
        loop {
            if self.eat("{") {
                loop {
                    if self.eat("}") {
                        return;
                    }
                    self.tree(&path, out);
                    self.eat(",");
                }
            }
            if self.eat("*") {
                out.push((path, None));
                return;
            }
            match self.ident() {
                Some(id) if id == "self" && !path.is_empty() => {}
                Some(id) => path.push(id),
                None => {
                    out.push((path, None));
                    return;
                }
            }
            if !self.eat("::") {
                let alias = if self.eat("as ") { self.ident() } else { None };
                out.push((path, alias));
                return;
            }
        }
    }
}

/// `rel` (starting with crate, super or self) as an absolute module path, seen from `here`.
fn absolute(here: &[String], rel: &[String]) -> Option<Vec<String>> {
    let mut base: Vec<String> = here.to_vec();
    let mut rest = rel;
    match rel.first().map(String::as_str) {
        Some("crate") => {
            base.clear();
            rest = &rel[1..];
        }
        Some("self") => rest = &rel[1..],
        Some("super") => {
            while rest.first().map(String::as_str) == Some("super") {
                base.pop()?;
                rest = &rest[1..];
            }
        }
        _ => return None,
    }
    base.extend(rest.iter().cloned());
    Some(base)
}

fn read_crate(root: &Path, skip: Option<&Path>) -> Crate {
    let mut paths = Vec::new();
    rust_files(root, skip, &mut paths);
    let mut krate = Crate {
        files: BTreeMap::new(),
        reexports: BTreeMap::new(),
        refs: BTreeMap::new(),
    };
    for file in paths {
        let module = module_path(root, &file);
        let code = code_only(&fs::read_to_string(&file).unwrap());
        let b = code.as_bytes();
        // Inline modules (`mod tests { … }`) are scopes of their own: (name, brace depth at entry,
        // whether it is test code).
        let mut scopes: Vec<(String, usize, bool)> = Vec::new();
        let mut depth = 0usize;
        let mut i = 0;
        while i < b.len() {
            let c = b[i];
            if c == b'{' {
                depth += 1;
                i += 1;
                continue;
            }
            if c == b'}' {
                depth -= 1;
                if scopes.last().is_some_and(|s| s.1 == depth) {
                    scopes.pop();
                }
                i += 1;
                continue;
            }
            if !is_ident(c) || (i > 0 && (is_ident(b[i - 1]) || b[i - 1] == b':')) {
                i += 1;
                continue;
            }
            let mut s = Scanner { b, i };
            let word = s.ident().unwrap();
            let here: Vec<String> = module
                .iter()
                .cloned()
                .chain(scopes.iter().map(|s| s.0.clone()))
                .collect();
            let in_tests =
                module.last().is_some_and(|m| m == "tests") || scopes.iter().any(|s| s.2);
            if word == "mod" {
                if let Some(name) = s.ident() {
                    if s.eat("{") {
                        let test = code[..i].trim_end().ends_with("#[cfg(test)]");
                        scopes.push((name, depth, test));
                        depth += 1;
                    }
                }
                i = s.i;
                continue;
            }
            let is_pub_use = word == "pub" && {
                let mut t = Scanner { b, i: s.i };
                if t.eat("(") {
                    while t.i < b.len() && b[t.i] != b')' {
                        t.i += 1;
                    }
                    t.i += 1;
                }
                let yes = t.ident().as_deref() == Some("use");
                if yes {
                    s.i = t.i;
                }
                yes
            };
            if in_tests {
                i = s.i;
                continue;
            }
            if word == "use" || is_pub_use {
                let mut named = Vec::new();
                s.tree(&[], &mut named);
                for (path, alias) in named {
                    let Some(abs) = absolute(&here, &path) else {
                        continue;
                    };
                    if is_pub_use && scopes.is_empty() {
                        if let Some(name) = alias.or_else(|| path.last().cloned()) {
                            krate
                                .reexports
                                .entry(module.clone())
                                .or_default()
                                .insert(name, abs.clone());
                        }
                    }
                    krate.refs.entry(module.clone()).or_default().push(abs);
                }
                i = s.i;
                continue;
            }
            if matches!(word.as_str(), "crate" | "super" | "self") && s.eat("::") {
                let mut path = vec![word];
                let mut named = Vec::new();
                s.tree(&path.clone(), &mut named);
                for (p, _) in named {
                    path = p;
                    if let Some(abs) = absolute(&here, &path) {
                        krate.refs.entry(module.clone()).or_default().push(abs);
                    }
                }
            }
            i = s.i.max(i + 1);
        }
        krate.files.insert(module, file);
    }
    krate
}

impl Crate {
    /// The module (file) that defines what `path` names, following re-exports.
    fn defining_file(&self, path: &[String], hops: usize) -> Option<Vec<String>> {
        let mut n = path.len();
        while n > 0 && !self.files.contains_key(&path[..n]) {
            n -= 1;
        }
        let module = path[..n].to_vec();
        if n < path.len() && hops < 8 {
            if let Some(target) = self.reexports.get(&module).and_then(|r| r.get(&path[n])) {
                let mut next = target.clone();
                next.extend(path[n + 1..].iter().cloned());
                if next != path {
                    return self.defining_file(&next, hops + 1);
                }
            }
        }
        Some(module)
    }

    /// Edges file → file, and the same folded to top-level modules.
    fn graphs(&self) -> (Graph<Vec<String>>, Graph<String>) {
        let mut files: Graph<Vec<String>> = BTreeMap::new();
        let mut modules: Graph<String> = BTreeMap::new();
        for (from, refs) in &self.refs {
            for r in refs {
                let Some(to) = self.defining_file(r, 0) else {
                    continue;
                };
                if &to == from || to.is_empty() || from.is_empty() {
                    continue;
                }
                if to[0] == from[0] {
                    files.entry(from.clone()).or_default().insert(to);
                } else {
                    modules
                        .entry(from[0].clone())
                        .or_default()
                        .insert(to[0].clone());
                }
            }
        }
        (files, modules)
    }
}

/// One cycle of `graph`, if it has any (as the nodes round it).
fn find_cycle<N: Ord + Clone>(graph: &BTreeMap<N, BTreeSet<N>>) -> Option<Vec<N>> {
    fn visit<N: Ord + Clone>(
        n: &N,
        graph: &BTreeMap<N, BTreeSet<N>>,
        state: &mut BTreeMap<N, u8>,
        stack: &mut Vec<N>,
    ) -> Option<Vec<N>> {
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in graph.get(n).into_iter().flatten() {
            match state.get(m).copied().unwrap_or(0) {
                1 => {
                    let at = stack.iter().position(|x| x == m).unwrap();
                    let mut cycle = stack[at..].to_vec();
                    cycle.push(m.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(m, graph, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if state.get(n).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, graph, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

/// Every group of nodes that reach each other (the strongly connected parts with more than one node).
fn loops<N: Ord + Clone>(graph: &BTreeMap<N, BTreeSet<N>>) -> Vec<BTreeSet<N>> {
    let reach = |from: &N| {
        let mut seen = BTreeSet::new();
        let mut todo = vec![from.clone()];
        while let Some(n) = todo.pop() {
            for m in graph.get(&n).into_iter().flatten() {
                if seen.insert(m.clone()) {
                    todo.push(m.clone());
                }
            }
        }
        seen
    };
    let reached: BTreeMap<N, BTreeSet<N>> = graph.keys().map(|n| (n.clone(), reach(n))).collect();
    let mut groups: Vec<BTreeSet<N>> = Vec::new();
    for (n, r) in &reached {
        if !r.contains(n) || groups.iter().any(|g| g.contains(n)) {
            continue;
        }
        groups.push(
            r.iter()
                .filter(|m| reached.get(*m).is_some_and(|back| back.contains(n)))
                .cloned()
                .collect(),
        );
    }
    groups
}

fn show(cycle: &[Vec<String>]) -> String {
    cycle
        .iter()
        .map(|m| m.join("::"))
        .collect::<Vec<_>>()
        .join(" → ")
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn no_import_cycle_between_modules_or_between_files_of_a_module() {
    let lib = read_crate(&src(), Some(&src().join("bin")));
    let (files, modules) = lib.graphs();
    assert!(
        modules.len() > 5 && files.len() > 20,
        "the scan found the crate's imports"
    );
    let bin = read_crate(&src().join("bin").join("racer"), None);
    let mut problems: Vec<String> = loops(&modules)
        .iter()
        .map(|g| {
            format!(
                "modules that import each other: {}",
                g.iter().cloned().collect::<Vec<_>>().join(", ")
            )
        })
        .collect();
    for (what, graph) in [
        ("files of one module", &files),
        ("racer's files", &bin.graphs().0),
    ] {
        for g in loops(graph) {
            let names: Vec<String> = g.iter().map(|m| m.join("::")).collect();
            problems.push(format!(
                "{what} that import each other: {}",
                names.join(", ")
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "import loops:\n{}",
        problems.join("\n")
    );
}

#[test]
fn the_check_sees_a_loop_through_a_re_export_and_an_inline_path() {
    // A module whose mod.rs defines an error its files use while it re-exports them: the loop
    // docs/design.md forbids, made of the kinds of path the scan must read.
    let dir = std::env::temp_dir().join(format!("racer-import-graph-{}", std::process::id()));
    let m = dir.join("m");
    fs::create_dir_all(&m).unwrap();
    fs::write(dir.join("lib.rs"), "pub mod m;\npub mod other;\n").unwrap();
    fs::write(
        dir.join("other.rs"),
        "pub fn f() -> crate::m::Thing { todo!() }\n",
    )
    .unwrap();
    fs::write(
        m.join("mod.rs"),
        "mod a;\npub use self::a::Thing;\npub struct Error;\n",
    )
    .unwrap();
    fs::write(
        m.join("a.rs"),
        "// use super::Nothing; (a comment)\nuse super::{self as up, Error};\npub struct Thing;\n\
         #[cfg(test)]\nmod tests {\n    use super::*;\n}\n",
    )
    .unwrap();
    let krate = read_crate(&dir, None);
    let (files, modules) = krate.graphs();
    let cycle = find_cycle(&files).expect("mod.rs → a.rs → mod.rs is a loop");
    assert_eq!(show(&cycle), "m → m::a → m");
    // `crate::m::Thing` in code resolves through the re-export to m::a.
    assert_eq!(
        modules
            .get("other")
            .map(|s| s.iter().cloned().collect::<Vec<_>>()),
        Some(vec!["m".to_string()])
    );
    // With the error in its own file the loop is gone; the test module's `super::*` is a.rs itself.
    fs::write(
        m.join("mod.rs"),
        "mod a;\nmod error;\npub use self::a::Thing;\npub use self::error::Error;\n",
    )
    .unwrap();
    fs::write(m.join("error.rs"), "pub struct Error;\n").unwrap();
    fs::write(m.join("a.rs"), "use super::{Error};\npub struct Thing;\n#[cfg(test)]\nmod tests {\n    use super::super::*;\n}\n")
        .unwrap();
    let krate = read_crate(&dir, None);
    assert_eq!(find_cycle(&krate.graphs().0), None);
    fs::remove_dir_all(&dir).unwrap();
}

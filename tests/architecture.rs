//! The dependency rule of `src/lib.rs`, checked on the source: which file imports which,
//! read from its `use crate::...` and `use super::...` paths (and inline `crate::` paths),
//! outside tests.
//!
//! - layers: `cli -> experiment -> report -> core`, never upward;
//! - inside the core, a fixed order (each module imports only modules before it);
//! - no cycle between files (a folder's children never import their `mod.rs` back when
//!   `mod.rs` uses them);
//! - only `cli/` and `main.rs` name clap or anyhow;
//! - no function outside tests is longer than 120 lines.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The core's modules in order: each may import only those before it (or itself).
const CORE_ORDER: &[&str] = &[
    "dual",
    "stats",
    "fsio",
    "optim",
    "imu",
    "model",
    "attitude",
    "session",
    "objective",
    "calibrate",
    "wellpath",
    "survey",
    "noise",
    "interop",
    "sim",
    "error",
    "pipeline",
];

/// The layer of a top-level module: 0 core, 1 report, 2 experiment, 3 cli.
fn layer(top: &str) -> usize {
    match top {
        "report" => 1,
        "experiment" => 2,
        "cli" | "main" => 3,
        _ => 0,
    }
}

/// One source file: its module path (e.g. `objective::kernel`) and its non-test text.
struct Source {
    module: Vec<String>,
    file: PathBuf,
    code: String,
}

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The module path of a file under src/ (`objective/kernel.rs` -> [objective, kernel];
/// `objective/mod.rs` -> [objective]; `lib.rs` -> []).
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
        parts.pop();
    }
    parts
}

/// The text of a file without comments and without its test module (everything from a
/// `#[cfg(test)]` followed by `mod tests` on), and without single `#[cfg(test)]` items.
fn strip(text: &str) -> String {
    let mut out = String::new();
    let mut lines = text.lines().peekable();
    while let Some(l) = lines.next() {
        let t = l.trim_start();
        if t.starts_with("#[cfg(test)]") {
            match lines.peek() {
                Some(n) if n.trim_start().starts_with("mod tests") => break,
                Some(_) => {
                    lines.next();
                    continue;
                }
                None => break,
            }
        }
        if t.starts_with("//") {
            continue;
        }
        let code = match l.find("//") {
            Some(i) if !l[..i].contains('"') => &l[..i],
            _ => l,
        };
        out.push_str(code);
        out.push('\n');
    }
    out
}

/// Modules declared `#[cfg(test)] mod name;` (test-only files), as module paths.
fn test_only_modules(sources: &[(Vec<String>, String)]) -> BTreeSet<Vec<String>> {
    let mut out = BTreeSet::new();
    for (module, text) in sources {
        let mut prev_cfg_test = false;
        for l in text.lines() {
            let t = l.trim();
            if prev_cfg_test {
                let name = t
                    .trim_start_matches("pub(crate) ")
                    .trim_start_matches("pub ")
                    .strip_prefix("mod ")
                    .and_then(|r| r.strip_suffix(';'));
                if let Some(name) = name {
                    let mut m = module.clone();
                    m.push(name.to_string());
                    out.insert(m);
                }
            }
            prev_cfg_test = t.starts_with("#[cfg(test)]");
        }
    }
    out
}

fn collect(dir: &Path, root: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src is readable").flatten() {
        let p = e.path();
        if p.is_dir() {
            collect(&p, root, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p.strip_prefix(root).expect("under src").to_path_buf());
        }
    }
}

fn sources() -> Vec<Source> {
    let root = src_dir();
    let mut files = Vec::new();
    collect(&root, &root, &mut files);
    let raw: Vec<(Vec<String>, String, PathBuf)> = files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(root.join(f)).expect("readable source");
            let mut m = module_of(f);
            if f == Path::new("main.rs") {
                m = vec!["main".into()];
            }
            (m, text, f.clone())
        })
        .collect();
    let pairs: Vec<(Vec<String>, String)> =
        raw.iter().map(|(m, t, _)| (m.clone(), t.clone())).collect();
    let test_only = test_only_modules(&pairs);
    raw.into_iter()
        .filter(|(m, _, _)| !test_only.iter().any(|t| m.starts_with(t)))
        .map(|(module, text, file)| Source {
            module,
            code: strip(&text),
            file,
        })
        .collect()
}

/// Every `crate::a::b::...` path and every `super::...` path of a use line, resolved to
/// absolute module paths (`super` relative to the file's module; a file's own `mod.rs`
/// is the module itself).
fn referenced_paths(s: &Source, is_dir_module: bool) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let code = &s.code;
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    // a folder module's relative paths into its children (`kernel::eval_batch`,
    // `pub use team::Team`)
    if is_dir_module {
        for l in code.lines() {
            let t = l.trim();
            let Some(name) = t
                .trim_start_matches("pub(crate) ")
                .trim_start_matches("pub ")
                .strip_prefix("mod ")
                .and_then(|r| r.strip_suffix(';'))
            else {
                continue;
            };
            let pat = format!("{name}::");
            let used = code
                .match_indices(&pat)
                .any(|(i, _)| i == 0 || !code[..i].ends_with(|c: char| ident(c) || c == ':'));
            if used {
                let mut m = s.module.clone();
                m.push(name.to_string());
                out.push(m);
            }
        }
    }
    for (i, _) in code.match_indices("crate::") {
        if i > 0 && code[..i].ends_with(|c: char| ident(c)) {
            continue;
        }
        out.push(path_at(&code[i + "crate::".len()..], vec![]));
    }
    // `super::` in use statements (the only place this crate writes them)
    for stmt in code.split(';') {
        let t = stmt.trim();
        let Some(rest) = t
            .strip_prefix("use super::")
            .or_else(|| t.strip_prefix("pub use super::"))
        else {
            continue;
        };
        // the parent of a file `a/b.rs` is `a`; of `a/b/mod.rs` (module a::b) also `a`
        let mut base = s.module.clone();
        base.pop();
        let mut rest = rest;
        while let Some(r) = rest.strip_prefix("super::") {
            base.pop();
            rest = r;
        }
        for p in expand_use(rest) {
            let mut full = base.clone();
            full.extend(p);
            out.push(full);
        }
    }
    out
}

/// The identifiers of a path starting at `s` (`a::b::{c, d}` gives [a, b]).
fn path_at(s: &str, mut acc: Vec<String>) -> Vec<String> {
    let name: String = s
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    if name.is_empty() {
        return acc;
    }
    let rest = &s[name.len()..];
    acc.push(name);
    match rest.strip_prefix("::") {
        Some(r) => path_at(r, acc),
        None => acc,
    }
}

/// The paths of a use tree (`a::{b, c::d}` gives [a, b], [a, c, d]).
fn expand_use(s: &str) -> Vec<Vec<String>> {
    let s = s
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .replace(" as ", "@")
        .replace(' ', "");
    fn go(s: &str, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
        if let Some(inner) = s.strip_prefix('{').and_then(|x| x.strip_suffix('}')) {
            let mut depth = 0;
            let mut start = 0;
            for (i, c) in inner.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        go(&inner[start..i], prefix.clone(), out);
                        start = i + 1;
                    }
                    _ => {}
                }
            }
            if start < inner.len() {
                go(&inner[start..], prefix, out);
            }
            return;
        }
        match s.split_once("::") {
            Some((head, tail)) => {
                let mut p = prefix;
                p.push(head.to_string());
                go(tail, p, out);
            }
            None => {
                let mut p = prefix;
                let name = s.split('@').next().unwrap_or(s);
                if !name.is_empty() && name != "*" && name != "self" {
                    p.push(name.to_string());
                }
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    go(&s, Vec::new(), &mut out);
    out
}

/// The deepest module of `modules` that `path` lies in.
fn resolve(path: &[String], modules: &BTreeSet<Vec<String>>) -> Vec<String> {
    (0..=path.len())
        .rev()
        .map(|k| path[..k].to_vec())
        .find(|p| modules.contains(p))
        .unwrap_or_default()
}

struct Graph {
    edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
    files: BTreeMap<Vec<String>, PathBuf>,
}

fn graph() -> Graph {
    let srcs = sources();
    let modules: BTreeSet<Vec<String>> = srcs.iter().map(|s| s.module.clone()).collect();
    let mut edges = BTreeMap::new();
    let mut files = BTreeMap::new();
    for s in &srcs {
        let dir_module = s.file.ends_with("mod.rs");
        let deps: BTreeSet<Vec<String>> = referenced_paths(s, dir_module)
            .iter()
            .map(|p| resolve(p, &modules))
            .filter(|m| m != &s.module && !m.is_empty())
            .collect();
        edges.insert(s.module.clone(), deps);
        files.insert(s.module.clone(), s.file.clone());
    }
    Graph { edges, files }
}

#[test]
fn layers_only_import_downward() {
    let g = graph();
    let mut bad = Vec::new();
    for (from, deps) in &g.edges {
        let Some(top) = from.first() else { continue };
        for to in deps {
            let (lf, lt) = (layer(top), layer(&to[0]));
            if lt > lf {
                bad.push(format!(
                    "{} imports {}",
                    g.files[from].display(),
                    to.join("::")
                ));
            }
        }
    }
    assert!(bad.is_empty(), "upward imports:\n{}", bad.join("\n"));
}

#[test]
fn the_core_imports_in_its_order() {
    let g = graph();
    let rank = |m: &str| CORE_ORDER.iter().position(|x| *x == m);
    let mut bad = Vec::new();
    for (from, deps) in &g.edges {
        let Some(top) = from.first() else { continue };
        if layer(top) != 0 {
            continue;
        }
        let rf = rank(top).unwrap_or_else(|| panic!("core module {top} not in CORE_ORDER"));
        for to in deps {
            if to[0] == *top || layer(&to[0]) != 0 {
                continue;
            }
            match rank(&to[0]) {
                Some(rt) if rt < rf => {}
                _ => bad.push(format!(
                    "{} imports {}",
                    g.files[from].display(),
                    to.join("::")
                )),
            }
        }
    }
    assert!(
        bad.is_empty(),
        "core imports out of order:\n{}",
        bad.join("\n")
    );
}

#[test]
fn no_file_depends_on_itself_through_others() {
    let g = graph();
    // depth-first search for a back edge
    fn visit(
        n: &Vec<String>,
        g: &Graph,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<Vec<String>>> {
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in g.edges.get(n).into_iter().flatten() {
            match state.get(m).copied().unwrap_or(0) {
                1 => {
                    let i = stack.iter().position(|x| x == m).unwrap_or(0);
                    let mut cycle = stack[i..].to_vec();
                    cycle.push(m.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, stack) {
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
    for n in g.edges.keys() {
        if state.get(n).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(c) = visit(n, &g, &mut state, &mut stack) {
                let names: Vec<String> =
                    c.iter().map(|m| g.files[m].display().to_string()).collect();
                panic!("import cycle: {}", names.join(" -> "));
            }
        }
    }
}

#[test]
fn only_the_command_line_names_clap_or_anyhow() {
    let bad: Vec<String> = sources()
        .iter()
        .filter(|s| !matches!(s.module.first().map(String::as_str), Some("cli" | "main")))
        .filter(|s| s.code.contains("clap::") || s.code.contains("anyhow"))
        .map(|s| s.file.display().to_string())
        .collect();
    assert!(bad.is_empty(), "clap or anyhow outside cli/: {bad:?}");
}

#[test]
fn no_function_outside_tests_is_longer_than_120_lines() {
    let mut long = Vec::new();
    for s in sources() {
        let lines: Vec<&str> = s.code.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            let t = l.trim_start();
            let is_fn = [
                "fn ",
                "pub fn ",
                "pub(crate) fn ",
                "pub(super) fn ",
                "unsafe fn ",
                "const fn ",
            ]
            .iter()
            .any(|p| t.starts_with(p))
                && !t.trim_end().ends_with(';');
            if !is_fn {
                continue;
            }
            let indent = l.len() - t.len();
            let close = format!("{}}}", " ".repeat(indent));
            if let Some(end) = lines[i + 1..].iter().position(|x| x.trim_end() == close) {
                if end + 2 > 120 {
                    long.push(format!(
                        "{}:{} ({} lines)",
                        s.file.display(),
                        t.trim(),
                        end + 2
                    ));
                }
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over 120 lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn the_checks_see_the_imports() {
    // the reader itself: a known edge and a known resolution
    let g = graph();
    let kernel = vec!["objective".to_string(), "kernel".to_string()];
    let deps = &g.edges[&kernel];
    assert!(
        deps.contains(&vec!["objective".to_string(), "epochs".to_string()]),
        "{deps:?}"
    );
    assert!(deps.contains(&vec!["model".to_string()]), "{deps:?}");
    assert_eq!(
        expand_use("a::{b, c::{d, e as f}}"),
        vec![
            vec!["a".to_string(), "b".into()],
            vec!["a".to_string(), "c".into(), "d".into()],
            vec!["a".to_string(), "c".into(), "e".into()],
        ]
    );
}

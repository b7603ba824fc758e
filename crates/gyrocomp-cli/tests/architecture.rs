//! The workspace's dependency rule (docs/architecture.md), checked on the source and on
//! Cargo.lock:
//!
//! - crates: `gyrocomp` (the library) <- `gyrocomp-report` <- `gyrocomp-cli`; Cargo
//!   keeps the direction, and Cargo.lock shows that nothing the library depends on,
//!   directly or not, is clap, indicatif, ctrlc, plotters, resvg or anyhow (nor the
//!   report crate's figure and command-line crates), and that the Python package depends
//!   on the library alone;
//! - inside the library, a fixed order of modules (each imports only modules before it);
//! - inside the report crate, the report modules never import the experiments;
//! - in no crate a cycle between files, read from every `crate::` path and every
//!   `super::` path outside tests (a folder's children never import their `mod.rs` back
//!   when `mod.rs` uses them);
//! - only the command line names clap or anyhow;
//! - the library names options in its own spelling (``option `rate_hz` ``, through
//!   `gyrocomp::spelling::opt`), never as a command-line flag, and every option it names
//!   is one of the command line's flags;
//! - no function outside tests is longer than 100 lines.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The library's modules in order: each may import only those before it (or itself).
const CORE_ORDER: &[&str] = &[
    "choice",
    "spelling",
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
    "workflow",
];

/// The crates of the workspace, bottom first.
const CRATES: &[&str] = &["gyrocomp", "gyrocomp-report", "gyrocomp-cli"];

/// The longest function allowed outside tests, in lines.
const MAX_FN_LINES: usize = 100;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// One source file: its module path (e.g. `objective::kernel`) and its non-test text.
struct Source {
    module: Vec<String>,
    file: PathBuf,
    code: String,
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

/// The non-test source files of one crate of the workspace.
fn sources(krate: &str) -> Vec<Source> {
    let root = workspace().join("crates").join(krate).join("src");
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
    // `super::` in use statements and inline (`super::calibrate::calibrate_cmd(..)`)
    for (i, _) in code.match_indices("super::") {
        let before = &code[..i];
        if before.ends_with(|c: char| ident(c) || c == ':') {
            continue;
        }
        let rest = &code[i + "super::".len()..];
        // inside an inline `mod x { .. }`, `super` is this file's module
        let mut module = s.module.clone();
        module.extend((0..inline_modules_open(before)).map(|_| "<inline>".to_string()));
        let paths = if before.trim_end().ends_with("use") {
            expand_use(&rest[..rest.find(';').unwrap_or(rest.len())])
        } else {
            vec![path_at(rest, vec![])]
        };
        for p in paths {
            let full = relative_to_parent(&module, p);
            if !full.iter().any(|x| x == "<inline>") {
                out.push(full);
            }
        }
    }
    out
}

/// How many inline modules (`mod avx2 {`) are open at the end of `code`.
fn inline_modules_open(code: &str) -> usize {
    let mut depth = 0usize;
    let mut open: Vec<usize> = Vec::new();
    for l in code.lines() {
        let t = l.trim();
        let t = t
            .strip_prefix("pub(crate) ")
            .or(t.strip_prefix("pub "))
            .unwrap_or(t);
        if t.starts_with("mod ") && t.ends_with('{') {
            open.push(depth);
        }
        for c in l.chars() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth = depth.saturating_sub(1);
                    if open.last() == Some(&depth) {
                        open.pop();
                    }
                }
                _ => {}
            }
        }
    }
    open.len()
}

/// A path read after `super::` in the file of `module` (leading `super`s included), made
/// absolute: the parent of a file `a/b.rs` is `a`; of `a/b/mod.rs` (module a::b) also `a`.
fn relative_to_parent(module: &[String], path: Vec<String>) -> Vec<String> {
    let mut base = module.to_vec();
    base.pop();
    let mut rest = path.as_slice();
    while let Some(("super", r)) = rest.split_first().map(|(h, r)| (h.as_str(), r)) {
        base.pop();
        rest = r;
    }
    base.extend(rest.iter().cloned());
    base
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

fn graph(krate: &str) -> Graph {
    let srcs = sources(krate);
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
        files.insert(s.module.clone(), Path::new(krate).join("src").join(&s.file));
    }
    Graph { edges, files }
}

/// The packages of Cargo.lock with the names of their dependencies.
fn lock() -> BTreeMap<String, Vec<String>> {
    let text = std::fs::read_to_string(workspace().join("Cargo.lock")).expect("Cargo.lock");
    lock_of(&text)
}

fn lock_of(text: &str) -> BTreeMap<String, Vec<String>> {
    let mut out = BTreeMap::new();
    for pkg in text.split("[[package]]").skip(1) {
        let name = pkg
            .lines()
            .find_map(|l| l.strip_prefix("name = "))
            .map(|n| n.trim_matches('"').to_string())
            .expect("a package has a name");
        let deps = pkg
            .split_once("dependencies = [")
            .map(|(_, d)| {
                d[..d.find(']').unwrap_or(d.len())]
                    .split(',')
                    .filter_map(|x| x.trim().trim_matches('"').split(' ').next())
                    .filter(|x| !x.is_empty())
                    .map(str::to_string)
                    .collect()
            })
            .unwrap_or_default();
        out.insert(name, deps);
    }
    out
}

/// The names in the `[dependencies]` table of a manifest (`nalgebra.workspace = true`,
/// `serde = { .. }`, `gyrocomp = { path = .. }`): the normal dependencies, not the
/// dev-dependencies that Cargo.lock lists beside them.
fn normal_dependencies(manifest: &str) -> Vec<String> {
    let Some((_, rest)) = manifest.split_once("\n[dependencies]\n") else {
        return Vec::new();
    };
    rest.split("\n[")
        .next()
        .unwrap_or("")
        .lines()
        .filter_map(|l| l.split_once('=').map(|(n, _)| n.trim()))
        .map(|n| n.trim_end_matches(".workspace").trim().to_string())
        .filter(|n| !n.is_empty() && !n.starts_with('#'))
        .collect()
}

/// The normal dependencies of a workspace crate, directly or not.
fn dependencies_of(krate: &str) -> BTreeSet<String> {
    let manifest =
        std::fs::read_to_string(workspace().join("crates").join(krate).join("Cargo.toml"))
            .expect("the crate's Cargo.toml");
    let mut lock = lock();
    // Cargo.lock lists a workspace crate's dev-dependencies with its normal ones: take
    // the workspace crates' from their manifests
    for k in CRATES {
        let m = std::fs::read_to_string(workspace().join("crates").join(k).join("Cargo.toml"))
            .expect("a workspace crate's Cargo.toml");
        lock.insert(k.to_string(), normal_dependencies(&m));
    }
    closure(&lock, normal_dependencies(&manifest))
}

/// Every package the packages `roots` depend on, directly or not, and the roots.
fn closure(lock: &BTreeMap<String, Vec<String>>, roots: Vec<String>) -> BTreeSet<String> {
    let mut seen: BTreeSet<String> = roots.iter().cloned().collect();
    let mut todo = roots;
    while let Some(p) = todo.pop() {
        for d in lock.get(&p).into_iter().flatten() {
            if seen.insert(d.clone()) {
                todo.push(d.clone());
            }
        }
    }
    seen
}

/// The front-end packages: the argument parser, the progress bars, the signal handler,
/// the figures, the application error crate.
const FRONT_END: &[&str] = &["clap", "indicatif", "ctrlc", "plotters", "resvg", "anyhow"];

#[test]
fn the_library_depends_on_no_front_end_crate() {
    let deps = dependencies_of("gyrocomp");
    let bad: Vec<_> = deps
        .iter()
        .filter(|d| FRONT_END.contains(&d.as_str()) || d.starts_with("gyrocomp-"))
        .collect();
    assert!(bad.is_empty(), "the library depends on {bad:?}");
    assert!(
        deps.contains("nalgebra") && deps.contains("rayon"),
        "{deps:?}"
    );
    let report = dependencies_of("gyrocomp-report");
    let bad: Vec<_> = ["clap", "indicatif", "ctrlc", "anyhow", "gyrocomp-cli"]
        .iter()
        .filter(|d| report.contains(**d))
        .collect();
    assert!(bad.is_empty(), "the report crate depends on {bad:?}");
    assert!(report.contains("plotters") && report.contains("gyrocomp"));
}

#[test]
fn the_python_package_depends_on_the_library_alone() {
    let manifest =
        std::fs::read_to_string(workspace().join("python/Cargo.toml")).expect("python/Cargo.toml");
    let names = normal_dependencies(&manifest);
    assert!(names.iter().any(|n| n == "gyrocomp"), "{names:?}");
    let bad: Vec<_> = names
        .iter()
        .filter(|n| FRONT_END.contains(&n.as_str()) || n.starts_with("gyrocomp-"))
        .collect();
    assert!(bad.is_empty(), "python/ depends on {bad:?}");
}

#[test]
fn the_library_imports_in_its_order() {
    let g = graph("gyrocomp");
    let rank = |m: &str| CORE_ORDER.iter().position(|x| *x == m);
    let mut bad = Vec::new();
    for (from, deps) in &g.edges {
        let Some(top) = from.first() else { continue };
        let rf = rank(top).unwrap_or_else(|| panic!("library module {top} not in CORE_ORDER"));
        for to in deps {
            if to[0] == *top {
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
        "library imports out of order:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_reports_never_import_the_experiments() {
    let g = graph("gyrocomp-report");
    let bad: Vec<String> = g
        .edges
        .iter()
        .filter(|(from, _)| from.first().is_some_and(|t| t != "experiment"))
        .flat_map(|(from, deps)| {
            deps.iter()
                .filter(|to| to[0] == "experiment")
                .map(|to| format!("{} imports {}", g.files[from].display(), to.join("::")))
        })
        .collect();
    assert!(bad.is_empty(), "upward imports:\n{}", bad.join("\n"));
}

/// A cycle of `g`, if it has one (depth-first search for a back edge).
fn cycle_of(g: &Graph) -> Option<Vec<String>> {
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
            if let Some(c) = visit(n, g, &mut state, &mut stack) {
                return Some(c.iter().map(|m| g.files[m].display().to_string()).collect());
            }
        }
    }
    None
}

#[test]
fn no_file_depends_on_itself_through_others_in_any_crate() {
    for krate in CRATES {
        if let Some(c) = cycle_of(&graph(krate)) {
            panic!("import cycle: {}", c.join(" -> "));
        }
    }
}

#[test]
fn only_the_command_line_names_clap_or_anyhow() {
    let bad: Vec<String> = ["gyrocomp", "gyrocomp-report"]
        .iter()
        .flat_map(|k| sources(k).into_iter().map(move |s| (k, s)))
        .filter(|(_, s)| s.code.contains("clap::") || s.code.contains("anyhow"))
        .map(|(k, s)| format!("{k}/src/{}", s.file.display()))
        .collect();
    assert!(
        bad.is_empty(),
        "clap or anyhow outside the command line: {bad:?}"
    );
}

/// Every `--flag` of a source text (after a character that is no part of a word).
fn flags_in(code: &str) -> Vec<String> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    for i in 0..b.len().saturating_sub(2) {
        let before_ok = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'-');
        if before_ok && b[i] == b'-' && b[i + 1] == b'-' && b[i + 2].is_ascii_lowercase() {
            let end = (i + 2..b.len())
                .find(|&j| !(b[j].is_ascii_alphanumeric() || b[j] == b'-'))
                .unwrap_or(b.len());
            out.push(code[i..end].to_string());
        }
    }
    out
}

/// Every name given to `opt("...")` in a source text.
fn options_named(code: &str) -> Vec<String> {
    code.match_indices("opt(\"")
        .filter(|(i, _)| *i == 0 || !code.as_bytes()[i - 1].is_ascii_alphanumeric())
        .filter_map(|(i, m)| {
            let rest = &code[i + m.len()..];
            rest.find('"').map(|e| rest[..e].to_string())
        })
        .collect()
}

/// Every long flag of the command line, of every command and subcommand, as the
/// library names it (`rate_hz`).
fn command_line_options() -> BTreeSet<String> {
    fn walk(c: &clap::Command, out: &mut BTreeSet<String>) {
        for a in c.get_arguments() {
            if let Some(l) = a.get_long() {
                out.insert(l.replace('-', "_"));
            }
        }
        for s in c.get_subcommands() {
            walk(s, out);
        }
    }
    let mut out = BTreeSet::new();
    walk(
        &<gyrocomp_cli::args::Cli as clap::CommandFactory>::command(),
        &mut out,
    );
    out
}

#[test]
fn the_library_names_options_in_its_spelling_and_only_the_command_lines() {
    // `gyrocomp import FILE --format imu_tk ...`: a command to run, quoted whole
    let commands = ["--format", "--accel", "--out"];
    let mut flags = Vec::new();
    let mut unknown = Vec::new();
    let known = command_line_options();
    let mut named = 0;
    for s in sources("gyrocomp") {
        for f in flags_in(&s.code) {
            let quoted_command = s.file == Path::new("model.rs") && commands.contains(&f.as_str());
            if !quoted_command {
                flags.push(format!("{}: {f}", s.file.display()));
            }
        }
        for name in options_named(&s.code) {
            named += 1;
            if !known.contains(&name) {
                unknown.push(format!("{}: {name}", s.file.display()));
            }
        }
    }
    assert!(
        flags.is_empty(),
        "command-line flags in the library's messages (write opt(\"name\")): {flags:?}"
    );
    assert!(
        unknown.is_empty(),
        "options the library names that the command line does not have: {unknown:?}"
    );
    assert!(named > 50, "the scan saw {named} options named");
    assert!(known.contains("rate_hz") && known.contains("pose_min_s"));
    assert_eq!(
        flags_in("a --rate-hz b, x--y, `--gyro-unit deg/s`"),
        ["--rate-hz", "--gyro-unit"]
    );
    assert_eq!(
        options_named("opt(\"a_b\") ;nopt(\"c\") within(opt(\"d\"),"),
        ["a_b", "d"]
    );
}

/// Functions of a source text longer than `max` lines: (first line, length).
fn long_functions(code: &str, max: usize) -> Vec<(String, usize)> {
    let lines: Vec<&str> = code.lines().collect();
    let mut long = Vec::new();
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
            if end + 2 > max {
                long.push((t.trim().to_string(), end + 2));
            }
        }
    }
    long
}

#[test]
fn no_function_outside_tests_is_longer_than_100_lines() {
    let long: Vec<String> = CRATES
        .iter()
        .flat_map(|k| sources(k).into_iter().map(move |s| (k, s)))
        .flat_map(|(k, s)| {
            long_functions(&s.code, MAX_FN_LINES)
                .into_iter()
                .map(move |(f, n)| format!("{k}/src/{}: {f} ({n} lines)", s.file.display()))
        })
        .collect();
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn the_checks_see_the_imports() {
    // the reader itself: a known edge, a known resolution, an inline super path, a lock
    let g = graph("gyrocomp");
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
    let s = Source {
        module: vec!["cli".into(), "commands".into()],
        file: PathBuf::from("cli/commands.rs"),
        code: "fn f() { super::calibrate::calibrate_cmd(a); }\nuse super::{x, y::z};\n".into(),
    };
    assert_eq!(
        referenced_paths(&s, false),
        vec![
            vec![
                "cli".to_string(),
                "calibrate".into(),
                "calibrate_cmd".into()
            ],
            vec!["cli".to_string(), "x".into()],
            vec!["cli".to_string(), "y".into(), "z".into()],
        ]
    );
    assert_eq!(inline_modules_open("mod a {\n fn f() {}\n"), 1);
    assert_eq!(inline_modules_open("mod a {\n fn f() {}\n}\n"), 0);
    let lock = lock_of(
        "[[package]]\nname = \"a\"\ndependencies = [\n \"b\",\n \"c 1.0\",\n]\n\n[[package]]\nname = \"b\"\ndependencies = [\"d\"]\n",
    );
    assert_eq!(
        closure(&lock, vec!["a".to_string()]),
        ["a", "b", "c", "d"].iter().map(|x| x.to_string()).collect()
    );
    assert_eq!(
        normal_dependencies("[package]\nname = \"x\"\n\n[dependencies]\nrand.workspace = true\nserde = { version = \"1\" }\n\n[dev-dependencies]\nproptest = \"1\"\n"),
        vec!["rand".to_string(), "serde".into()]
    );
    assert_eq!(
        long_functions("fn a() {\n    x;\n}\n", 2),
        vec![("fn a() {".to_string(), 3)]
    );
}

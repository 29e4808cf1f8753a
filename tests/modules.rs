//! The crate's top-level modules form a graph without cycles, and the core never uses an adapter. Every `crate::`
//! path in `src/` (the library, not the binary) outside `#[cfg(test)]` items counts, inline paths and grouped
//! imports (`crate::{a, b}`) included; comments and string literals do not.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Modules that adapt the core to a tool (a renderer, an engine, charts); the core may not use them.
const ADAPTERS: &[&str] = &["plot", "plugin", "render"];

/// Known arrows from the core into an adapter, each with the file that draws it and why it is still there.
/// Arrows allowed despite the rules, each named with its one file (none now: the analysis chart, which closed the
/// cycle audio -> plot -> sync -> rhythm -> audio, moved from `audio` into `plot::analysis`).
const ALLOWED: &[(&str, &str, &str)] = &[];

/// `text` without comments, and with string and character literals emptied (they may hold braces or `crate::`).
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        let rest = &text[i..];
        if rest.starts_with("//") {
            i += rest.find('\n').unwrap_or(rest.len());
        } else if rest.starts_with("/*") {
            i += rest.find("*/").map_or(rest.len(), |k| k + 2);
        } else if let Some(hashes) = raw_string_start(rest) {
            let close = format!("\"{}", "#".repeat(hashes));
            let open = hashes + 2;
            i += open + rest[open..].find(&close).map_or(rest.len() - open, |k| k + close.len());
            out.push_str("\"\"");
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            i = j + 1;
            out.push_str("\"\"");
        } else if b[i] == b'\'' && char_literal_len(rest).is_some() {
            i += char_literal_len(rest).unwrap_or(1);
            out.push_str("' '");
        } else {
            let c = rest.chars().next().unwrap_or(' ');
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

/// The number of `#` of a raw string starting `text` (`r"`, `r#"`, ...), if one does.
fn raw_string_start(text: &str) -> Option<usize> {
    let t = text.strip_prefix('r')?;
    let hashes = t.len() - t.trim_start_matches('#').len();
    t[hashes..].starts_with('"').then_some(hashes)
}

/// The length of a character literal starting `text` (`'x'`, `'\n'`, `'\u{..}'`); `None` for a lifetime.
fn char_literal_len(text: &str) -> Option<usize> {
    let mut chars = text.char_indices().skip(1);
    let (_, c) = chars.next()?;
    if c == '\\' {
        // Skip the escaped character, which may itself be a quote.
        return text.get(3..)?.find('\'').map(|k| k + 4);
    }
    let (k, next) = chars.next()?;
    (next == '\'').then_some(k + 1)
}

/// `code` without the items under `#[cfg(test)]` (a `mod tests { .. }` or any other item).
fn without_tests(code: &str) -> String {
    let mut s = code.to_string();
    while let Some(at) = s.find("#[cfg(test)]") {
        let after = at + "#[cfg(test)]".len();
        let b = s.as_bytes();
        let mut k = after;
        while k < b.len() && b[k] != b'{' && b[k] != b';' {
            k += 1;
        }
        if k < b.len() && b[k] == b'{' {
            let mut depth = 0;
            while k < b.len() {
                match b[k] {
                    b'{' => depth += 1,
                    b'}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    _ => {}
                }
                k += 1;
            }
        }
        s.replace_range(at..(k + 1).min(s.len()), "");
    }
    s
}

/// The top-level modules named by every `crate::` path in `code`.
fn crate_paths(code: &str) -> Vec<String> {
    let ident = |t: &str| -> String { t.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect() };
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(k) = rest.find("crate::") {
        let before = rest[..k].chars().next_back();
        rest = &rest[k + "crate::".len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let t = rest.trim_start();
        if let Some(group) = t.strip_prefix('{') {
            // Top-level entries of the group: split at commas outside nested braces.
            let (mut depth, mut start) = (0usize, 0usize);
            for (i, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        out.push(ident(group[start..i].trim_start()));
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.push(ident(group[start..i].trim_start()));
                        start = i + 1;
                    }
                    _ => {}
                }
            }
        } else {
            out.push(ident(t));
        }
    }
    out.retain(|m| !m.is_empty() && m != "self");
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Edges `from -> to` between top-level modules, with the files (relative to the crate) that draw each.
type Graph = BTreeMap<String, BTreeMap<String, BTreeSet<String>>>;

fn module_graph() -> Graph {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = root.join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut graph = Graph::new();
    for file in files {
        let rel = file.strip_prefix(&src).expect("under src");
        let top = rel.components().next().expect("a path").as_os_str().to_string_lossy();
        let top = top.trim_end_matches(".rs").to_string();
        // The binary is its own crate (an adapter over the library); lib.rs is the root that names every module.
        if top == "bin" || top == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let node = graph.entry(top.clone()).or_default();
        for to in crate_paths(&without_tests(&code_only(&text))) {
            if to != top && to != "prelude" {
                let shown = Path::new("src").join(rel).to_string_lossy().replace('\\', "/");
                node.entry(to).or_default().insert(shown);
            }
        }
    }
    graph
}

/// Every simple cycle through `start` whose other modules sort after it (so each cycle is listed once).
fn cycles_from(graph: &Graph, start: &str) -> Vec<Vec<String>> {
    fn walk(graph: &Graph, start: &str, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
        let here = path.last().cloned().unwrap_or_default();
        for next in graph.get(&here).into_iter().flat_map(|m| m.keys()) {
            if next == start {
                out.push(path.clone());
            } else if next.as_str() > start && !path.contains(next) {
                path.push(next.clone());
                walk(graph, start, path, out);
                path.pop();
            }
        }
    }
    let mut out = Vec::new();
    walk(graph, start, &mut vec![start.to_string()], &mut out);
    out
}

fn without_allowed(mut graph: Graph) -> Graph {
    for (from, to, file) in ALLOWED {
        let files = graph.get_mut(*from).and_then(|m| m.remove(*to));
        // Allowed arrows are named exactly: one that is gone, or drawn from another file too, must be looked at.
        let want: BTreeSet<String> = [file.to_string()].into();
        assert_eq!(
            files,
            Some(want),
            "the allowed arrow {from} -> {to} changed: update ALLOWED"
        );
    }
    graph
}

#[test]
fn top_level_modules_have_no_cycles() {
    let graph = without_allowed(module_graph());
    let cycles: Vec<String> = graph
        .keys()
        .flat_map(|m| cycles_from(&graph, m))
        .map(|c| {
            let arrows: Vec<String> = c
                .iter()
                .zip(c.iter().cycle().skip(1))
                .map(|(a, b)| format!("{a} -> {b} ({})", names(&graph[a][b])))
                .collect();
            arrows.join(", ")
        })
        .collect();
    assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
}

#[test]
fn the_core_uses_no_adapter() {
    let graph = without_allowed(module_graph());
    let mut wrong = Vec::new();
    for (from, to) in graph.iter().filter(|(m, _)| !ADAPTERS.contains(&m.as_str())) {
        for (adapter, files) in to.iter().filter(|(m, _)| ADAPTERS.contains(&m.as_str())) {
            wrong.push(format!("{from} -> {adapter} ({})", names(files)));
        }
    }
    assert!(wrong.is_empty(), "core modules using adapters:\n{}", wrong.join("\n"));
    // The plugin draws nothing itself and takes what it shows from the frame layer, not from the renderer.
    assert!(!graph["plugin"].contains_key("render"), "plugin -> render");
}

#[test]
fn the_path_reader_sees_every_form_of_path() {
    let code = r#"
        use crate::a::B;
        use crate::{b, c::{D, E}, self};
        fn f() { let x = crate::d::g(); let s = "crate::nope"; let c = '{'; let q = '\''; let e = '\u{7b}'; }
        // crate::comment
        /// [`crate::doc`]
        fn h<'a>(x: &'a str) -> &'a str { x }
        #[cfg(test)]
        mod tests { use crate::test_only; fn k() { if true { crate::also_test(); } } }
        #[cfg(test)]
        use crate::test_use;
        fn l() { crate::e::f() }
    "#;
    let found = crate_paths(&without_tests(&code_only(code)));
    assert_eq!(found, ["a", "b", "c", "d", "e"]);
    assert_eq!(raw_string_start("r#\"x\"#"), Some(1));
    assert_eq!(raw_string_start("r\"x\""), Some(0));
    assert_eq!(raw_string_start("rx"), None);
}

fn names(files: &BTreeSet<String>) -> String {
    files.iter().cloned().collect::<Vec<_>>().join(", ")
}

//! The workspace's modules depend downward only: no module imports one that
//! imports it back, directly or through others (file by file, as
//! `docs/architecture.md` lays them out). A module's imports are read from
//! its source: every `crate::`, `super::` and `self::` path outside its
//! tests, each naming the deepest module it reaches.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use gyrolens_testkit::run::workspace_root;

/// The modules of the crate whose source is `src`: module path → source text.
fn modules(src: &Path) -> BTreeMap<Vec<String>, String> {
    let mut out = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("a source folder") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let relative = path.strip_prefix(src).expect("inside src");
            let mut parts: Vec<String> = relative
                .with_extension("")
                .iter()
                .map(|p| p.to_string_lossy().into_owned())
                .collect();
            if matches!(
                parts.last().map(String::as_str),
                Some("mod" | "lib" | "main")
            ) {
                parts.pop();
            }
            // A `tests.rs` is a module's tests, which may reach anywhere.
            if parts.last().is_some_and(|p| p == "tests") {
                continue;
            }
            let text = std::fs::read_to_string(&path).expect("a source file");
            out.insert(parts, without_tests(&text));
        }
    }
    out
}

/// `text` without its `#[cfg(test)] mod … { … }` blocks and `//` comments.
fn without_tests(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let after = &rest[at..];
        let Some(open) = after.find('{') else {
            rest = "";
            break;
        };
        let mut depth = 0;
        let mut end = after.len();
        for (i, c) in after[open..].char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = open + i + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        rest = &after[end..];
    }
    out.push_str(rest);
    out.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every module path `text` names from module `here` (whose `super` is its
/// parent, whether its file is `here.rs` or `here/mod.rs`).
fn named(text: &str, here: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes = text.as_bytes();
    for head in ["crate::", "super::", "self::"] {
        let mut from = 0;
        while let Some(at) = text[from..].find(head) {
            let start = from + at;
            from = start + head.len();
            // Only where a path starts, not inside `gyrolens_core::` or `foo_self::`.
            if start > 0 && (bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_') {
                continue;
            }
            let mut base: Vec<String> = match head {
                "crate::" => Vec::new(),
                "self::" => here.to_vec(),
                _ => here[..here.len().saturating_sub(1)].to_vec(),
            };
            let tail = &text[from..];
            let path_len = tail
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(tail.len());
            let mut segments: Vec<&str> = tail[..path_len]
                .split("::")
                .filter(|s| !s.is_empty())
                .collect();
            while segments.first() == Some(&"super") {
                base.pop();
                segments.remove(0);
            }
            base.extend(segments.iter().map(|s| s.to_string()));
            // A group: `use super::{a, b::c}` names each.
            let group = &tail[path_len..];
            if let Some(inner) = group.strip_prefix('{') {
                let close = inner.find('}').unwrap_or(inner.len());
                for item in inner[..close].split(',') {
                    let item = item.split(" as ").next().unwrap_or("").trim();
                    if !item.is_empty() {
                        let mut path = base.clone();
                        path.extend(item.split("::").map(str::to_owned));
                        out.push(path);
                    }
                }
            } else {
                out.push(base);
            }
        }
    }
    out
}

/// The import graph of the crate at `src`: module → modules it uses.
fn graph(src: &Path) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let modules = modules(src);
    let known: BTreeSet<Vec<String>> = modules.keys().cloned().collect();
    let deepest = |path: &[String]| {
        (0..=path.len())
            .rev()
            .map(|n| path[..n].to_vec())
            .find(|p| known.contains(p))
    };
    modules
        .iter()
        .map(|(here, text)| {
            let uses = named(text, here)
                .iter()
                .filter_map(|p| deepest(p))
                .filter(|p| p != here)
                .collect();
            (here.clone(), uses)
        })
        .collect()
}

/// A cycle of the graph, if it has one (as the path that closes it).
fn cycle(graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<String>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        Open,
        Done,
    }
    fn visit(
        node: &Vec<String>,
        graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        marks: &mut BTreeMap<Vec<String>, Mark>,
        path: &mut Vec<Vec<String>>,
    ) -> Option<Vec<String>> {
        match marks.get(node) {
            Some(Mark::Done) => return None,
            Some(Mark::Open) => {
                let start = path.iter().position(|p| p == node).unwrap_or(0);
                let mut names: Vec<String> = path[start..].iter().map(|p| p.join("::")).collect();
                names.push(node.join("::"));
                return Some(names);
            }
            None => {}
        }
        marks.insert(node.clone(), Mark::Open);
        path.push(node.clone());
        for next in graph.get(node).into_iter().flatten() {
            if let Some(found) = visit(next, graph, marks, path) {
                return Some(found);
            }
        }
        path.pop();
        marks.insert(node.clone(), Mark::Done);
        None
    }
    let mut marks = BTreeMap::new();
    graph
        .keys()
        .find_map(|node| visit(node, graph, &mut marks, &mut Vec::new()))
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    for krate in ["core", "app", "testkit"] {
        let src = workspace_root().join(krate).join("src");
        let g = graph(&src);
        assert!(g.len() > 3, "{krate}: {} modules read", g.len());
        if let Some(c) = cycle(&g) {
            panic!("{krate}: an import cycle: {}", c.join(" → "));
        }
    }
}

#[test]
fn the_reader_sees_a_cycle_when_there_is_one() {
    // Two modules naming each other, one through a group.
    let mut g = BTreeMap::new();
    let a = vec!["a".to_owned()];
    let b = vec!["b".to_owned()];
    let text_a = "use crate::b::Thing;\n#[cfg(test)]\nmod tests { use crate::c; }";
    let text_b = "use super::{a::Other, b};";
    let known = [a.clone(), b.clone()];
    for (here, text) in [(&a, text_a), (&b, text_b)] {
        let uses: BTreeSet<Vec<String>> = named(&without_tests(text), here)
            .into_iter()
            .filter_map(|p| known.iter().find(|k| p.starts_with(k)).cloned())
            .filter(|p| p != here)
            .collect();
        g.insert(here.clone(), uses);
    }
    let found = cycle(&g).expect("a and b import each other");
    assert_eq!(found.first(), found.last());
    g.insert(b.clone(), BTreeSet::new());
    assert!(cycle(&g).is_none());
}

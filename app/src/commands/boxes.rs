//! `gyrolens boxes`: the box tree, like `mp4dump`.

use std::io::Write as _;
use std::path::Path;

use anyhow::Context as _;
use gyrolens_core::container::BoxTree;
use gyrolens_core::container::dump::{dump, render_text};
use gyrolens_core::container::sniff::why_not_a_movie;
use gyrolens_core::container::tree::BoxNode;
use gyrolens_core::source::FileSource;

use super::{finish, output, written};
use crate::Failure;

/// The first box of `nodes` (depth first) that has something wrong: its path and what.
fn first_error(nodes: &[BoxNode], parent: &str) -> Option<(String, String)> {
    nodes.iter().find_map(|b| {
        let path = format!("{parent}/{}", b.fourcc);
        b.error
            .clone()
            .map(|e| (path.clone(), e))
            .or_else(|| first_error(&b.children, &path))
    })
}

/// Prints the tree; malformed boxes are shown inline and the walk goes on.
/// Exits 1 when the file is no movie or a box is malformed (said on
/// standard error after the tree), 2 for a directory or a missing file.
pub fn run(file: &Path, json: bool) -> Result<(), Failure> {
    if file.is_dir() {
        return Err(Failure::Usage(anyhow::anyhow!(
            "{} is a directory, not a file",
            file.display()
        )));
    }
    let source =
        FileSource::open(file).with_context(|| format!("cannot read {}", file.display()))?;
    let tree = BoxTree::read(&source);
    let nodes = dump(&source, &tree);
    let mut out = output(None, &[])?;
    if json {
        let text = serde_json::to_string_pretty(&nodes)?;
        written(writeln!(out, "{text}"))?;
    } else {
        written(write!(out, "{}", render_text(&nodes)))?;
    }
    finish(out)?;
    let name = file.display().to_string();
    if !tree.boxes.iter().any(|b| &b.fourcc.0 == b"moov") {
        return Err(Failure::Unreadable(anyhow::anyhow!(why_not_a_movie(
            &name, &source, &tree
        ))));
    }
    match first_error(&tree.boxes, "") {
        Some((path, error)) => Err(Failure::Unreadable(anyhow::anyhow!(
            "{name}: box {path}: {error}"
        ))),
        None => Ok(()),
    }
}

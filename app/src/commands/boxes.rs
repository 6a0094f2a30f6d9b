//! `gyrolens boxes`: the box tree, like `mp4dump`.

use std::io::Write as _;
use std::path::Path;

use anyhow::Context as _;
use gyrolens_core::container::BoxTree;
use gyrolens_core::container::dump::{dump, render_text};
use gyrolens_core::source::FileSource;

use super::{finish, output, written};
use crate::Failure;

/// Prints the tree; malformed boxes are shown inline and the walk goes on.
pub fn run(file: &Path, json: bool) -> Result<(), Failure> {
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
    finish(out)
}

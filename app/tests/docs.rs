//! The command-line pages' examples (`docs/cli/*.md`, their ```console
//! blocks) are run as written and must print what the pages say, with
//! [trycmd]: `...` on a line of its own stands for any lines, `[..]` for any
//! text within a line (timings, sizes that vary), `? failed` for a non-zero
//! exit. They run in a scratch folder that sees the repository's `assets/`
//! (the pages speak from the repository's root), one page after another
//! writing its files there.

mod common;

use common::{gyrolens, workspace_root};

#[test]
fn every_documented_example_prints_what_its_page_says() {
    let root = workspace_root();
    let scratch = std::env::temp_dir().join(format!("gyrolens-docs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).expect("a scratch folder");
    std::os::unix::fs::symlink(root.join("assets"), scratch.join("assets"))
        .expect("assets linked into the scratch folder");
    // trycmd runs each page's commands in the test's own folder: this test is
    // alone in its binary, so it may move there.
    std::env::set_current_dir(&scratch).expect("into the scratch folder");
    trycmd::TestCases::new()
        .register_bin("gyrolens", gyrolens())
        .timeout(std::time::Duration::from_secs(300))
        .case(root.join("docs/cli/*.md"));
}

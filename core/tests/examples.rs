//! The broken files the documentation's examples read are shipped in
//! `assets/examples/`, built byte by byte by the testkit: a shipped file
//! must be what its builder makes, so neither can drift.

use gyrolens_testkit::examples;
use gyrolens_testkit::run::workspace_root;

#[test]
fn the_shipped_examples_are_what_their_builders_make() {
    let dir = workspace_root().join("assets/examples");
    for (name, build) in examples::all() {
        let path = dir.join(name);
        let expected = build();
        if std::env::var_os("UPDATE_EXAMPLES").is_some() {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&path, &expected).unwrap();
        }
        let shipped = std::fs::read(&path).unwrap_or_default();
        assert!(
            shipped == expected,
            "assets/examples/{name} is stale: run this test with UPDATE_EXAMPLES=1"
        );
    }
}

//! coop-dynamics against Pinocchio 4.1 (tests/fixtures/*.json at the repository root).
use crate::support;

#[test]
fn matches_pinocchio_fixtures() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    support::fixtures::check_all(&root);
}

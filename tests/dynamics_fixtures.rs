//! coop's dynamics against Pinocchio 4.1: every `tests/fixtures/*.json` (written by
//! `tests/fixtures/generate.py`) is read and every quantity compared at 1e-9 relative to
//! max(1, |reference|). Fails if no fixture file exists.
//!
//! The comparison code is shared with coop-dynamics' own test of the same name.
#[path = "../crates/coop-dynamics/tests/support/fixtures.rs"]
mod fixtures;

#[test]
fn dynamics_match_pinocchio_fixtures() {
    // The facade re-exports the crate the comparison code calls.
    let _: fn(&coop::dynamics::Chain) -> usize = coop::dynamics::Chain::dof;
    fixtures::check_all(std::path::Path::new(env!("CARGO_MANIFEST_DIR")));
}

//! Test support shared by coop's crates; a dev-dependency only (`publish = false`).
//!
//! - [`compare`]: the relative error of computed numbers against a reference;
//! - [`alloc`]: the counting global allocator of the no-allocation tests (docs/reliability.md);
//! - [`fuzz`]: the structure-aware text mutations, the case count (`COOP_FUZZ_CASES`) and the
//!   per-thread scratch folder of the fuzz tests;
//! - [`svg`]: the figures' text checks;
//! - [`urdf`]: an independent reading of URDF joint transforms (the kinematics tests' oracle).

pub mod alloc;
pub mod compare;
pub mod fuzz;
pub mod svg;
pub mod urdf;

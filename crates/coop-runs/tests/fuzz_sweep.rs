//! Fuzzing the sweep-file loader (docs/reliability.md, "Fuzzing"): structure-aware mutations of
//! a sweep file with `[set]`, `[grid]` and `[random]` (values replaced by extreme and wrong ones,
//! lines deleted, duplicated or inserted, bytes changed, cuts) must load or fail with an error,
//! never panic; a sweep that loads must enumerate a shard of its runs, find each by its id, give
//! each its overrides and results.csv row, in bounded time and memory (a shard's runs only).
//!
//! `cargo test -p coop-runs --test integration fuzz_sweep::` runs 128 cases;
//! `COOP_FUZZ_CASES=1000000 cargo test --release -p coop-runs --test integration fuzz_sweep::`
//! runs a million.

use coop_runs::sweep::{Shard, Sweep};
use coop_testkit::fuzz::{self, apply_lines, toml_values};
use proptest::prelude::*;

/// Values a TOML value may be replaced by.
const VALUES: &[&str] = &[
    "nan",
    "inf",
    "-1",
    "0",
    "1e308",
    "9223372036854775807",
    "10000000",
    "10000001",
    "5",
    "\"x\"",
    "\"../x\"",
    "\"/dev/zero\"",
    "\"\"",
    "[]",
    "[1.0]",
    "[1.0, 2.0]",
    "[[1.0, 2.0], [3.0]]",
    "{}",
    "true",
    "{ uniform = [-1e308, 1e308] }",
    "{ uniform = [2.0, 1.0] }",
    "{ uniform = [[0.0, 1.0], 2.0] }",
    "{ normal = { mean = 1e308, std = 1e308 } }",
    "{ normal = { mean = 0.0, std = -1.0 } }",
    "{ normal = { mean = [0.0, 0.0, 0.0], std = 0.01 } }",
    "{ poisson = 1 }",
    "[\"ctc\", \"pd_g\", \"nope\"]",
    "[\"faults.sensor_noise.seed\"]",
];

/// Lines an edit may insert.
const SNIPPETS: &[&str] = &[
    "[set]",
    "[grid]",
    "[random]",
    "samples = 3",
    "samples = 10000000",
    "seed = -1",
    "\"simulation.duration\" = 0.01",
    "\"controllers.ctcc.kp\" = [1.0, 2.0]",
    "\"controllers.new.kind\" = \"ctc\"",
    "\"a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s.t.u.v.w.x.y.z.a.b.c.d.e.f.g\" = 1",
    "\"include\" = [\"x.toml\"]",
    "\"object.file\" = \"/dev/zero\"",
    "\"arms.7.urdf\" = \"x.urdf\"",
    "\"mismatch.object_mass_scale\" = { uniform = [0.5, 1.5] }",
    "seed_keys = [\"faults.sensor_noise.seed\"]",
    "scenario = 5",
    "extra = 1",
    "\u{0}",
    "[",
    "\"",
];

fn base() -> &'static str {
    static BASE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    BASE.get_or_init(|| {
        let ctc = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples/dual_two_link/ctc.toml");
        format!(
            "scenario = {:?}\n[set]\n\"simulation.duration\" = 0.01\n\"controllers.ctc.kd\" = 4.0\n\
             [grid]\ncontroller = [\"ctc\", \"pd_g\"]\n\"controllers.ctc.kp\" = [5.0, 10.0]\n\
             [random]\nsamples = 3\nseed = 7\n\"mismatch.object_mass_scale\" = {{ uniform = [0.8, 1.5] }}\n\
             \"object.initial_pose_error\" = {{ normal = {{ mean = [0.0, 0.0, 0.0], std = [0.01, 0.01, 0.02] }} }}\n",
            ctc.display().to_string()
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz::cases(128), ..ProptestConfig::default() })]

    #[test]
    fn mutated_sweep_files_load_or_fail_cleanly(edits in prop::collection::vec(fuzz::edit(VALUES, SNIPPETS), 1..5)) {
        let text = apply_lines(base(), &edits, toml_values);
        let path = fuzz::scratch_dir("sweep").join("sweep.toml");
        std::fs::write(&path, &text).unwrap();
        let Ok(sweep) = Sweep::load(&path) else {
            return Ok(());
        };
        // A shard of at most ~4 runs, however many the sweep has.
        let n = sweep.run_count();
        prop_assert!(n >= 1);
        let parts = n.div_ceil(4);
        let shard = Some(Shard::new(n / 3 % parts, parts).unwrap());
        let runs = sweep.shard_runs(shard);
        prop_assert!(runs.len() <= 5, "{} runs in a shard of {n}", runs.len());
        let blank = coop_runs::sweep::RunSummary::failed("fuzz".into());
        for r in &runs {
            prop_assert_eq!(sweep.run_by_id(&r.id), Some(r.clone()));
            prop_assert!(!sweep.overrides(r).is_empty() || sweep.file.set.is_empty());
            prop_assert_eq!(sweep.row(r, &blank).len(), sweep.columns().len());
        }
    }
}

/// The base sweep loads (the mutants start from a valid file).
#[test]
fn the_base_sweep_loads() {
    let path = fuzz::scratch_dir("sweep").join("sweep.toml");
    std::fs::write(&path, base()).unwrap();
    let s = Sweep::load(&path).unwrap();
    assert_eq!(s.run_count(), 12);
}

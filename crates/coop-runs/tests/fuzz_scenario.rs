//! Fuzzing the scenario and object loaders with includes (docs/reliability.md, "Fuzzing"):
//! structure-aware mutations of the dual two-link example — its `common.toml` (included), the
//! three-line scenario that includes it, and its object file — and `--set`-style overrides must
//! load or fail with an error, never panic; a scenario that loads must set up (`Simulation::new`)
//! or fail cleanly, and take three control steps without a panic.
//!
//! `cargo test -p coop-runs --test integration fuzz_scenario::` runs 128 cases;
//! `COOP_FUZZ_CASES=1000000 cargo test --release --workspace --test integration fuzz_scenario::`
//! runs a million. A failing case is shrunk and kept by proptest in
//! tests/fuzz_scenario.proptest-regressions (committed).
use std::path::Path;

use coop_scenario::{LoadOptions, Override, Scenario};
use coop_sim::Simulation;
use coop_testkit::fuzz::{self, apply_lines, toml_values, Edit};
use proptest::prelude::*;

/// Values a TOML value may be replaced by.
const VALUES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-320",
    "-1",
    "1e12",
    "1e-12",
    "4294967296",
    "9223372036854775807",
    "\"x\"",
    "\"../x\"",
    "\"/dev/zero\"",
    "[]",
    "[1.0]",
    "[nan, 0.0, 0.0]",
    "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
    "{}",
    "true",
    "\"\"",
    "2",
];

/// Text an edit may insert (at a line start).
const SNIPPETS: &[&str] = &[
    "include = \"common.toml\"\n",
    "include = \"s.toml\"\n",
    "include = [\"object.toml\"]\n",
    "[simulation]\nsubsteps = 0\n",
    "[simulation]\nintegrator = \"dopri5\"\n",
    "[[arms]]\nname = \"left\"\n",
    "name = \"../escaped\"\n",
    "[faults]\ntorque_limit = -1.0\n",
    "[[faults.actuator]]\narm = \"left\"\njoint = 7\nkind = \"lock\"\nfrom = 0.0\n",
    "[faults.sensor_noise]\nposition_std = [1.0, 1.0, 1.0]\nvelocity_std = [-1.0, 0.0, 0.0]\n",
    "[faults]\ndelay = 0.003\n",
    "[faults]\ndelay = 1e300\n",
    "[faults.joint_noise]\nposition_std = 1e300\nvelocity_std = 0.1\n",
    "[[faults.grasp_slip]]\narm = \"right\"\nfrom = 0.0\noffset = [1e3, 0.0, 0.0]\n",
    "[[faults.grasp_slip]]\narm = \"left\"\nfrom = 0.0\noffset = [0.01, 0.0]\n",
    "[mismatch]\nobject_mass_scale = 0.0\n",
    "[disturbance]\nnoise = { std = [1.0, 1.0, 1.0], sample_rate = 0.0 }\n",
    "[grasps.extra]\nposition = [0.0, 0.0]\n",
    "kind = \"spatial\"\n",
    "[logging]\nrate = 1e9\n",
    "posture = { kp = 1.0, kd = 1.0 }\n",
    "\u{0}",
    "[",
    "\"",
];

struct Base {
    common: String,
    object: String,
    top: String,
}

fn base() -> &'static Base {
    static BASE: std::sync::OnceLock<Base> = std::sync::OnceLock::new();
    BASE.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let ex = root.join("examples/dual_two_link");
        let urdf = root.join("robots/two_link.urdf");
        Base {
            common: std::fs::read_to_string(ex.join("common.toml"))
                .unwrap()
                .replace("../../robots/two_link.urdf", &urdf.display().to_string()),
            object: std::fs::read_to_string(ex.join("object.toml")).unwrap(),
            top: "include = \"common.toml\"\nname = \"fuzz\"\ncontroller = \"ftismc_tuned\"\n\
                  [simulation]\nduration = 0.01\n"
                .to_string(),
        }
    })
}

/// Loads, sets up and takes three steps; any result but a panic is fine. Stepping is skipped for a
/// scenario of more than 64 plant steps per control step (a mutant may ask for 10⁸ substeps within
/// the run's step limit; that is bounded work, but not for a fuzzer's case).
fn exercise(top: &Path, sets: &[Override]) {
    let options = LoadOptions {
        controller: None,
        sets,
        relocate: None,
    };
    let Ok(s) = Scenario::load_with(top, &options) else {
        return;
    };
    if s.simulation.substeps > 64 {
        return;
    }
    let Ok(mut sim) = Simulation::new(&s) else {
        return;
    };
    for _ in 0..3 {
        if sim.finished() || sim.step().is_err() {
            break;
        }
    }
    let _ = sim.finish();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz::cases(128), ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenarios_load_or_fail_cleanly(
        which in 0usize..3,
        edits in prop::collection::vec(fuzz::edit(VALUES, SNIPPETS), 1..5),
    ) {
        let b = base();
        let d = fuzz::scratch_dir("scenario");
        let (mut common, mut object, mut top) = (b.common.clone(), b.object.clone(), b.top.clone());
        match which {
            0 => common = apply_lines(&common, &edits, toml_values),
            1 => object = apply_lines(&object, &edits, toml_values),
            _ => top = apply_lines(&top, &edits, toml_values),
        }
        std::fs::write(d.join("common.toml"), common).unwrap();
        std::fs::write(d.join("object.toml"), object).unwrap();
        std::fs::write(d.join("s.toml"), top).unwrap();
        exercise(&d.join("s.toml"), &[]);
    }

    #[test]
    fn overrides_load_or_fail_cleanly(
        key in prop::sample::select(&[
            "simulation.duration", "simulation.substeps", "simulation.control_period",
            "arms.left.initial_joints", "arms.0.base_rpy", "controllers.ftismc_tuned.lambda",
            "object.initial_pose_error", "mismatch.link_mass_scale.left", "logging.rate",
            "name", "controller", "faults.torque_limit", "simulation", "arms.9.name", "x.y",
        ][..]),
        value in prop::sample::select(VALUES),
        junk in "[ -~]{0,12}",
    ) {
        let b = base();
        let d = fuzz::scratch_dir("scenario");
        std::fs::write(d.join("common.toml"), &b.common).unwrap();
        std::fs::write(d.join("object.toml"), &b.object).unwrap();
        std::fs::write(d.join("s.toml"), &b.top).unwrap();
        for text in [format!("{key}={value}"), format!("{key}={junk}"), junk.clone()] {
            if let Ok(o) = Override::parse(&text) {
                exercise(&d.join("s.toml"), &[o]);
            }
        }
    }
}

/// The mutations reach both outcomes: over a fixed sample some mutants load and some are refused.
#[test]
fn mutants_both_load_and_fail() {
    let b = base();
    let d = fuzz::scratch_dir("scenario").join("both");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("object.toml"), &b.object).unwrap();
    std::fs::write(d.join("s.toml"), &b.top).unwrap();
    let (mut ok, mut err) = (0, 0);
    for i in 0..100usize {
        let common = apply_lines(
            &b.common,
            &[Edit::Value(i * 5, VALUES[i % VALUES.len()])],
            toml_values,
        );
        std::fs::write(d.join("common.toml"), common).unwrap();
        match Scenario::load(d.join("s.toml"), None) {
            Ok(_) => ok += 1,
            Err(_) => err += 1,
        }
    }
    assert!(ok > 5 && err > 5, "{ok} loaded, {err} refused");
}

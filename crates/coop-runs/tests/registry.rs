//! The controller registry: a kind registered by the user's binary is accepted by scenario files,
//! `coop check`'s feasibility report, `run_scenario` and `Simulation`, with its own typed keys and
//! located errors; the built-ins are registered the same way.
use std::sync::Once;

use coop_control::{ComputedTorque, PdGains};
use coop_runs::{run_scenario, RunOptions};
use coop_sim::controllers::{resolve, Built, ControllerInfo};
use coop_sim::scenario::ControllerEntry;
use coop_sim::{register_controller, ControllerKind, SimError};

use crate::common;

/// The user's keys: computed torque with its gains given as a natural frequency and a damping
/// ratio (kp = ω², kd = 2ζω).
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Tuned {
    omega: f64,
    zeta: f64,
}

fn build<P: coop_sim::pose::SimPose<D>, const D: usize>(
    e: &ControllerEntry,
) -> Result<Built<P, D>, SimError> {
    let g: Tuned = resolve(
        e,
        &[(
            "default",
            Tuned {
                omega: 1.0,
                zeta: 1.0,
            },
        )],
    )?;
    let gains = PdGains {
        kp: g.omega * g.omega,
        kd: 2.0 * g.zeta * g.omega,
    };
    let c = ComputedTorque::<D>::new(gains).map_err(|e| SimError::Config(e.to_string()))?;
    let info = ControllerInfo {
        name: e.name.clone(),
        kind: e.kind.clone(),
        observer: None,
        has_sigma: false,
        gains: serde_json::to_value(&g).unwrap(),
    };
    Ok((Box::new(c), info))
}

fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        register_controller(
            "test_tuned_ctc",
            ControllerKind {
                check: Box::new(|e| {
                    resolve::<Tuned>(
                        e,
                        &[(
                            "default",
                            Tuned {
                                omega: 1.0,
                                zeta: 1.0,
                            },
                        )],
                    )
                    .map(drop)
                }),
                planar: Box::new(build::<nalgebra::Vector3<f64>, 3>),
                spatial: Box::new(build::<nalgebra::Isometry3<f64>, 6>),
            },
        )
        .unwrap();
    });
}

#[test]
fn a_registered_kind_runs_from_a_scenario_file_as_the_built_in_it_wraps() {
    register();
    // ω = √10, ζ = 20 / (2√10): kp = 10, kd = 20, dual_two_link's CTC gains.
    let omega = 10f64.sqrt();
    let body = format!(
        "[simulation]\nduration = 1.0\n[controllers.mine]\nkind = \"test_tuned_ctc\"\n\
         omega = {omega:?}\nzeta = {:?}\n",
        20.0 / (2.0 * omega)
    );
    let (s, _) = common::scenario("registry-run", &body, Some("mine"));
    let mine = run_scenario(&s, RunOptions::default()).unwrap().summary;
    assert_eq!(mine.controller_kind, "test_tuned_ctc");
    assert_eq!(mine.gains["omega"], omega);
    let (c, _) = common::scenario(
        "registry-ctc",
        "[simulation]\nduration = 1.0\n",
        Some("ctc"),
    );
    let ctc = run_scenario(&c, RunOptions::default()).unwrap().summary;
    // kp = ω² and kd = 2ζω round to 10 and 20 within an ulp or so: the same run to 1e-9.
    let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(b.abs());
    assert!(mine.ok && ctc.ok);
    assert!(rel(mine.rms_error_norm_position, ctc.rms_error_norm_position) < 1e-9);
    assert!(rel(mine.max_internal_force, ctc.max_internal_force) < 1e-9);
    // coop check's report builds it too.
    let report = coop_runs::feasibility::check(&s, 20).unwrap();
    let text = format!("{report:?}");
    assert!(
        text.contains("controller `mine` (selected): kind test_tuned_ctc, gains accepted"),
        "{text}"
    );
    assert!(coop_sim::controller_kinds().contains(&"test_tuned_ctc".to_string()));
}

#[test]
fn a_registered_kinds_unknown_key_is_located_and_unknown_kinds_list_it() {
    register();
    let body = "[simulation]\nduration = 0.1\n[controllers.mine]\nkind = \"test_tuned_ctc\"\nomega = 2.0\nzetta = 1.0\n";
    let (s, _) = common::scenario("registry-bad-key", body, Some("mine"));
    let e = run_scenario(&s, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("controllers.mine")
            && e.contains("zetta")
            && e.contains("registry-bad-key.toml"),
        "{e}"
    );
    let body = "[simulation]\nduration = 0.1\n[controllers.mine]\nkind = \"nope\"\n";
    let (s, _) = common::scenario("registry-bad-kind", body, Some("mine"));
    let e = run_scenario(&s, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown controller kind \"nope\" (known: ftismc, backstepping, ctc, pd_g, ")
            && e.contains("test_tuned_ctc"),
        "{e}"
    );
}

#[test]
fn registering_a_taken_or_malformed_name_is_refused() {
    register();
    let kind = || ControllerKind {
        check: Box::new(|_| Ok(())),
        planar: Box::new(build::<nalgebra::Vector3<f64>, 3>),
        spatial: Box::new(build::<nalgebra::Isometry3<f64>, 6>),
    };
    for (name, text) in [
        ("ctc", "already registered"),
        ("test_tuned_ctc", "already registered"),
        ("with space", "not a kind name"),
        ("", "not a kind name"),
    ] {
        let e = register_controller(name, kind()).unwrap_err().to_string();
        assert!(e.contains(text), "{name}: {e}");
    }
}

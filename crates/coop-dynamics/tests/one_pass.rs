//! The one-pass algorithms give what the separate ones give, on the shipped arms and the mixed test
//! chain, each with its base at a general pose and translated only (`support::one_pass`):
//! `arm_terms` = `jacobian_dot` + `crba` + `gravity` + `coriolis_matrix`, and
//! `plant_terms` = `jacobian_dot` + `crba` + `nonlinear_effects`.
use coop_dynamics::{
    arm_terms, coriolis_matrix, crba, gravity, jacobian_dot, nonlinear_effects, plant_terms, Chain,
    DynamicsError, Workspace,
};
use nalgebra::Isometry3;
use proptest::prelude::*;

use crate::support;
use support::one_pass::{chains, rel_err};

type Algorithm = fn(&Chain, &mut Workspace, &[f64], &[f64]) -> Result<(), DynamicsError>;
/// A named output of the workspace.
type Output = (&'static str, fn(&Workspace) -> &[f64]);

/// A workspace whose outputs are all NaN, so that every output the one-pass algorithm owns must be
/// written.
fn garbage(chain: &Chain) -> Workspace {
    let mut ws = Workspace::new(chain);
    ws.mass_matrix.fill(f64::NAN);
    ws.coriolis.fill(f64::NAN);
    ws.gravity_torque.fill(f64::NAN);
    ws.nonlinear.fill(f64::NAN);
    ws.jacobian.fill(f64::NAN);
    ws.jacobian_dot.fill(f64::NAN);
    ws
}

/// Runs `one_pass` on a garbage workspace and `separate` on a fresh one, then compares the named
/// outputs, the tip pose, and that the per-body poses were left alone.
fn check(
    chain: &Chain,
    q: &[f64],
    qd: &[f64],
    one_pass: Algorithm,
    separate: &[Algorithm],
    outputs: &[Output],
) -> Result<(), TestCaseError> {
    let n = chain.dof();
    let (q, qd) = (&q[..n], &qd[..n]);
    let mut sep = Workspace::new(chain);
    for f in separate {
        f(chain, &mut sep, q, qd).unwrap();
    }
    let mut one = garbage(chain);
    one_pass(chain, &mut one, q, qd).unwrap();
    let tol = 1e-12;
    for (what, get) in outputs {
        let e = rel_err(get(&one), get(&sep));
        prop_assert!(e <= tol, "{}: {} error {:e}", chain.tip_link(), what, e);
    }
    prop_assert!(
        (one.tip_pose.to_homogeneous() - sep.tip_pose.to_homogeneous()).amax() <= tol,
        "tip pose"
    );
    // Per-body poses are forward_kinematics' job: left as Workspace::new made them.
    prop_assert!(one.body_poses.iter().all(|p| *p == Isometry3::identity()));
    Ok(())
}

fn crba2(c: &Chain, ws: &mut Workspace, q: &[f64], _qd: &[f64]) -> Result<(), DynamicsError> {
    crba(c, ws, q)
}

fn gravity2(c: &Chain, ws: &mut Workspace, q: &[f64], _qd: &[f64]) -> Result<(), DynamicsError> {
    gravity(c, ws, q)
}

const SHARED: [Output; 4] = [
    ("jacobian", |w| w.jacobian.as_slice()),
    ("jacobian_dot", |w| w.jacobian_dot.as_slice()),
    ("mass_matrix", |w| w.mass_matrix.as_slice()),
    ("jdot_qdot", |w| w.jdot_qdot.as_slice()),
];

proptest! {
    #[test]
    fn arm_terms_matches_the_separate_algorithms(
        q in prop::collection::vec(-3.0f64..3.0, 7),
        qd in prop::collection::vec(-2.0f64..2.0, 7),
    ) {
        let mut outputs = SHARED.to_vec();
        outputs.push(("coriolis", |w| w.coriolis.as_slice()));
        outputs.push(("gravity", |w| w.gravity_torque.as_slice()));
        for chain in chains() {
            check(&chain, &q, &qd, arm_terms, &[jacobian_dot, crba2, gravity2, coriolis_matrix], &outputs)?;
        }
    }

    #[test]
    fn plant_terms_matches_the_separate_algorithms(
        q in prop::collection::vec(-3.0f64..3.0, 7),
        qd in prop::collection::vec(-2.0f64..2.0, 7),
    ) {
        let mut outputs = SHARED.to_vec();
        outputs.push(("nonlinear", |w| w.nonlinear.as_slice()));
        for chain in chains() {
            check(&chain, &q, &qd, plant_terms, &[jacobian_dot, crba2, nonlinear_effects], &outputs)?;
        }
    }
}

/// Wrong lengths, a NaN and a workspace of another chain are refused.
fn refuses_bad_input(f: Algorithm) {
    let chains = chains();
    let chain = &chains[2];
    let n = chain.dof();
    let mut ws = Workspace::new(chain);
    let ok = vec![0.1; n];
    assert!(f(chain, &mut ws, &ok[..n - 1], &ok).is_err());
    assert!(f(chain, &mut ws, &ok, &ok[..n - 1]).is_err());
    let mut bad = ok.clone();
    bad[3] = f64::NAN;
    assert!(f(chain, &mut ws, &ok, &bad).is_err());
    let mut small = Workspace::new(&chains[0]);
    assert!(f(chain, &mut small, &ok, &ok).is_err());
}

#[test]
fn arm_terms_refuses_bad_input() {
    refuses_bad_input(arm_terms);
}

#[test]
fn plant_terms_refuses_bad_input() {
    refuses_bad_input(plant_terms);
}

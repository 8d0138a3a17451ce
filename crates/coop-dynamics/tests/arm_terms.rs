//! `arm_terms` (one pass) gives what `jacobian_dot`, `crba`, `gravity` and `coriolis_matrix` give
//! separately, on the shipped arms and the mixed test chain, each with its base at a general pose
//! and translated only (`support::one_pass`).
use coop_dynamics::{arm_terms, coriolis_matrix, crba, gravity, jacobian_dot, Chain, Workspace};
use nalgebra::Isometry3;
use proptest::prelude::*;

mod support;
use support::one_pass::{chains, rel_err};

fn check(chain: &Chain, q: &[f64], qd: &[f64]) -> Result<(), TestCaseError> {
    let n = chain.dof();
    let (q, qd) = (&q[..n], &qd[..n]);
    let mut sep = Workspace::new(chain);
    jacobian_dot(chain, &mut sep, q, qd).unwrap();
    crba(chain, &mut sep, q).unwrap();
    gravity(chain, &mut sep, q).unwrap();
    coriolis_matrix(chain, &mut sep, q, qd).unwrap();
    // Start from garbage so that every output must be written.
    let mut one = Workspace::new(chain);
    one.mass_matrix.fill(f64::NAN);
    one.coriolis.fill(f64::NAN);
    one.gravity_torque.fill(f64::NAN);
    one.jacobian.fill(f64::NAN);
    one.jacobian_dot.fill(f64::NAN);
    arm_terms(chain, &mut one, q, qd).unwrap();
    let tol = 1e-12;
    let pairs = [
        ("jacobian", one.jacobian.as_slice(), sep.jacobian.as_slice()),
        (
            "jacobian_dot",
            one.jacobian_dot.as_slice(),
            sep.jacobian_dot.as_slice(),
        ),
        (
            "mass_matrix",
            one.mass_matrix.as_slice(),
            sep.mass_matrix.as_slice(),
        ),
        ("coriolis", one.coriolis.as_slice(), sep.coriolis.as_slice()),
        (
            "gravity",
            one.gravity_torque.as_slice(),
            sep.gravity_torque.as_slice(),
        ),
        (
            "jdot_qdot",
            one.jdot_qdot.as_slice(),
            sep.jdot_qdot.as_slice(),
        ),
    ];
    for (what, a, b) in pairs {
        let e = rel_err(a, b);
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

proptest! {
    #[test]
    fn arm_terms_matches_the_separate_algorithms(
        q in prop::collection::vec(-3.0f64..3.0, 7),
        qd in prop::collection::vec(-2.0f64..2.0, 7),
    ) {
        for chain in chains() {
            check(&chain, &q, &qd)?;
        }
    }
}

#[test]
fn arm_terms_refuses_bad_input() {
    let chains = chains();
    let chain = &chains[2];
    let n = chain.dof();
    let mut ws = Workspace::new(chain);
    let ok = vec![0.1; n];
    assert!(arm_terms(chain, &mut ws, &ok[..n - 1], &ok).is_err());
    assert!(arm_terms(chain, &mut ws, &ok, &ok[..n - 1]).is_err());
    let mut bad = ok.clone();
    bad[3] = f64::NAN;
    assert!(arm_terms(chain, &mut ws, &ok, &bad).is_err());
    let mut small = Workspace::new(&chains[0]);
    assert!(arm_terms(chain, &mut small, &ok, &ok).is_err());
}

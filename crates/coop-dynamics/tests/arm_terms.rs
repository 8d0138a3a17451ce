//! `arm_terms` (one pass) gives what `jacobian_dot`, `crba`, `gravity` and `coriolis_matrix` give
//! separately, on the shipped arms and the mixed test chain, base placed at a general pose.
use coop_dynamics::{arm_terms, coriolis_matrix, crba, gravity, jacobian_dot, Chain, Workspace};
use nalgebra::{DMatrix, Isometry3, Vector3};
use proptest::prelude::*;

fn chains() -> Vec<Chain> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    [
        ("robots/two_link.urdf", "base_link", "tool"),
        ("robots/ur5.urdf", "base_link", "tool0"),
        ("robots/panda.urdf", "panda_link0", "panda_hand"),
        ("tests/fixtures/urdf/mixed.urdf", "base_link", "tool"),
    ]
    .iter()
    .flat_map(|&(file, base, tip)| {
        let mut c = Chain::from_urdf_file(root.join(file), base, tip).unwrap();
        c.set_gravity(Vector3::new(0.3, -1.0, -9.7));
        // A rotated base, and a translated one (whose rotation the algorithms skip).
        let mut rotated = c.clone();
        rotated.set_base_pose(Isometry3::new(
            Vector3::new(0.4, -0.3, 0.8),
            Vector3::new(0.5, -0.7, 1.1),
        ));
        c.set_base_pose(Isometry3::translation(0.4, -0.3, 0.8));
        [rotated, c]
    })
    .collect()
}

/// max |a − b| / max(1, max |b|)
fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    (a - b).iter().fold(0.0f64, |m, x| m.max(x.abs())) / scale
}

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
        ("jacobian", &one.jacobian, &sep.jacobian),
        ("jacobian_dot", &one.jacobian_dot, &sep.jacobian_dot),
        ("mass_matrix", &one.mass_matrix, &sep.mass_matrix),
        ("coriolis", &one.coriolis, &sep.coriolis),
    ];
    for (what, a, b) in pairs {
        let e = rel_err(a, b);
        prop_assert!(e <= tol, "{}: {} error {:e}", chain.tip_link(), what, e);
    }
    let g = DMatrix::from_column_slice(n, 1, one.gravity_torque.as_slice());
    let g0 = DMatrix::from_column_slice(n, 1, sep.gravity_torque.as_slice());
    prop_assert!(rel_err(&g, &g0) <= tol, "gravity {:e}", rel_err(&g, &g0));
    let a = DMatrix::from_column_slice(6, 1, one.jdot_qdot.as_slice());
    let b = DMatrix::from_column_slice(6, 1, sep.jdot_qdot.as_slice());
    prop_assert!(rel_err(&a, &b) <= tol, "jdot_qdot {:e}", rel_err(&a, &b));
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

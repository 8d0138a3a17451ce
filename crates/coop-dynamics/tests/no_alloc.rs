//! The algorithms allocate nothing once the workspace exists (counted by a global allocator).

use coop_dynamics::{
    aba, arm_terms, coriolis_matrix, crba, forward_kinematics, gravity, jacobian, jacobian_dot,
    nonlinear_effects, plant_terms, rnea, Chain, Workspace,
};

#[global_allocator]
static GLOBAL: coop_testkit::alloc::Counting = coop_testkit::alloc::Counting;

fn allocations() -> u64 {
    coop_testkit::alloc::thread_allocations()
}

#[test]
fn algorithms_do_not_allocate() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let chains = [
        ("robots/panda.urdf", "panda_link0", "panda_hand"),
        ("tests/fixtures/urdf/mixed.urdf", "base_link", "tool"),
        ("robots/two_link.urdf", "base_link", "tool"),
    ];
    for (file, base, tip) in chains {
        let mut chain = Chain::from_urdf_file(root.join(file), base, tip).unwrap();
        chain.set_base_pose(nalgebra::Isometry3::new(
            nalgebra::Vector3::new(0.1, -0.2, 0.3),
            nalgebra::Vector3::new(0.3, 0.2, -0.1),
        ));
        let mut ws = Workspace::new(&chain);
        let n = chain.dof();
        let q: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.4).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.5 - 0.2 * i as f64).collect();
        let qdd: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
        let bad = vec![f64::NAN; n];
        let before = allocations();
        for _ in 0..3 {
            forward_kinematics(&chain, &mut ws, &q).unwrap();
            jacobian(&chain, &mut ws, &q).unwrap();
            jacobian_dot(&chain, &mut ws, &q, &qd).unwrap();
            rnea(&chain, &mut ws, &q, &qd, &qdd).unwrap();
            nonlinear_effects(&chain, &mut ws, &q, &qd).unwrap();
            crba(&chain, &mut ws, &q).unwrap();
            coriolis_matrix(&chain, &mut ws, &q, &qd).unwrap();
            gravity(&chain, &mut ws, &q).unwrap();
            arm_terms(&chain, &mut ws, &q, &qd).unwrap();
            plant_terms(&chain, &mut ws, &q, &qd).unwrap();
            aba(&chain, &mut ws, &q, &qd, &qdd).unwrap();
            // Rejected inputs do not allocate either.
            assert!(rnea(&chain, &mut ws, &q[..n - 1], &qd, &qdd).is_err());
            assert!(crba(&chain, &mut ws, &bad).is_err());
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{file}: {} allocations in the algorithms",
            after - before
        );
        // The counter works: a Vec allocates.
        let v = std::hint::black_box(vec![1.0f64; 8]);
        assert!(
            allocations() > after,
            "the counting allocator saw no allocation"
        );
        drop(v);
    }
}

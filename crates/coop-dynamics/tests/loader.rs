//! Loader behaviour: lumping, frames, limits, base pose, size.

use coop_dynamics::{crba, forward_kinematics, gravity, Chain, JointKind, Workspace};
use nalgebra::{Isometry3, Vector3};

/// This thread's CPU time in seconds (`CLOCK_THREAD_CPUTIME_ID`): the loader's own work, which a
/// machine loaded by other processes does not inflate as it does wall time.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we pass; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn repo() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A chain of `n` revolute joints with a fixed side link on every link: 2n + 1 links.
fn long_urdf(n: usize) -> String {
    let mut s =
        String::from("<?xml version=\"1.0\"?>\n<robot name=\"long\">\n<link name=\"l0\"/>\n");
    let inertial = r#"<inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>"#;
    for i in 1..=n {
        let axis = ["1 0 0", "0 1 0", "0 0 1"][i % 3];
        s += &format!(
            "<link name=\"l{i}\">{inertial}</link>\n<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{p}\"/><child link=\"l{i}\"/><origin xyz=\"0 0 0.1\" rpy=\"0.1 0 0\"/><axis xyz=\"{axis}\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n",
            p = i - 1
        );
        s += &format!(
            "<link name=\"s{i}\">{inertial}</link>\n<joint name=\"f{i}\" type=\"fixed\"><parent link=\"l{i}\"/><child link=\"s{i}\"/><origin xyz=\"0.02 0 0\" rpy=\"0 0 0\"/></joint>\n"
        );
    }
    s + "</robot>\n"
}

#[test]
fn thousands_of_links_load_quickly() {
    let xml = long_urdf(1500); // 3001 links, 3000 joints
    let t0 = thread_cpu_s();
    let chain = Chain::from_urdf_str(&xml, "l0", "l1500").unwrap();
    let elapsed = thread_cpu_s() - t0;
    assert_eq!(chain.dof(), 1500);
    assert!((chain.total_mass() - 1500.0 * 0.2).abs() < 1e-9);
    // The issue asks for "well under a second" of work (urdf-rs's XML parsing is nearly all of
    // it). On-CPU time, not wall time: a shared machine's load does not make the loader slower.
    println!("loading 3001 links took {elapsed:.3} s on CPU");
    assert!(
        elapsed < 1.0,
        "loading 3001 links took {elapsed:.3} s on CPU"
    );
    // A chain through part of it, and the algorithms on a long chain.
    let part = Chain::from_urdf_str(&xml, "l100", "l150").unwrap();
    assert_eq!(part.dof(), 50);
    let mut ws = Workspace::new(&part);
    crba(&part, &mut ws, &vec![0.1; 50]).unwrap();
    assert!(ws.mass_matrix.clone().cholesky().is_some());
}

#[test]
fn panda_fingers_are_lumped_into_the_hand() {
    let chain = Chain::from_urdf_file(
        repo().join("robots/panda.urdf"),
        "panda_link0",
        "panda_hand",
    )
    .unwrap();
    assert_eq!(chain.dof(), 7);
    assert!(chain
        .joint_kinds()
        .iter()
        .all(|k| *k == JointKind::Revolute));
    // panda_link1..7, link8 (massless), hand 0.73 and two fingers of 0.015 kg.
    let arm = 4.970684 + 0.646926 + 3.228604 + 3.587895 + 1.225946 + 1.666555 + 0.735522;
    assert!((chain.total_mass() - (arm + 0.73 + 2.0 * 0.015)).abs() < 1e-12);
    let hand = chain.body_inertia(6).unwrap();
    assert!((hand.mass - (0.735522 + 0.73 + 0.03)).abs() < 1e-12);
    let limits = chain.joint_limits();
    assert_eq!(limits[3].lower, Some(-3.0718));
    assert_eq!(limits[3].upper, Some(-0.0698));
    assert_eq!(chain.body_link_names()[0], "panda_link1");
}

#[test]
fn two_link_limits_and_frames() {
    let chain =
        Chain::from_urdf_file(repo().join("robots/two_link.urdf"), "base_link", "tool").unwrap();
    let l = chain.joint_limits()[0];
    assert_eq!(l.effort, Some(100.0));
    assert_eq!(l.velocity, Some(10.0));
    assert!((l.upper.unwrap() - std::f64::consts::PI).abs() < 1e-15);
    let off = chain.tip_offset();
    assert!((off.translation.vector - Vector3::new(0.3, 0.0, 0.0)).norm() < 1e-15);
    // Body poses are the child link frames.
    let mut ws = Workspace::new(&chain);
    forward_kinematics(&chain, &mut ws, &[0.5, 0.0]).unwrap();
    assert!(ws.body_poses[0].translation.vector.norm() < 1e-15);
    let p1 = ws.body_poses[1].translation.vector;
    assert!((p1 - Vector3::new(0.3 * 0.5f64.cos(), 0.3 * 0.5f64.sin(), 0.0)).norm() < 1e-15);
    assert!((ws.body_poses[1].rotation.angle() - 0.5).abs() < 1e-15);
}

#[test]
fn continuous_joints_have_no_position_limits_and_axes_are_normalised() {
    let chain = Chain::from_urdf_file(
        repo().join("tests/fixtures/urdf/mixed.urdf"),
        "base_link",
        "tool",
    )
    .unwrap();
    assert_eq!(chain.joint_names(), ["j1", "j2", "j4", "j5"]);
    assert_eq!(
        chain.joint_kinds(),
        [
            JointKind::Revolute,
            JointKind::Prismatic,
            JointKind::Revolute,
            JointKind::Revolute
        ]
    );
    assert_eq!(chain.joint_limits()[2].lower, None);
    assert_eq!(chain.joint_limits()[2].upper, None);
    assert_eq!(chain.joint_limits()[1].lower, Some(-0.4));
    // Body inertias in the URDF link frames: the lumped finger etc. stay in link4's body.
    let b = chain.body_inertia(2).unwrap();
    assert!((b.mass - (1.0 + 0.1)).abs() < 1e-15);
    assert!(chain.body_inertia(4).is_none());
    let sym = b.rotational - b.rotational.transpose();
    assert!(sym.norm() < 1e-18);
}

#[test]
fn gravity_and_base_pose_setters() {
    let mut chain =
        Chain::from_urdf_file(repo().join("robots/two_link.urdf"), "base_link", "tool").unwrap();
    assert_eq!(*chain.gravity(), Vector3::new(0.0, 0.0, -9.81));
    let mut ws = Workspace::new(&chain);
    gravity(&chain, &mut ws, &[0.0, 0.0]).unwrap();
    assert_eq!(
        ws.gravity_torque.as_slice(),
        [0.0, 0.0],
        "gravity normal to the plane of motion"
    );
    // Stand the arm's plane up: base rotated +90° about x puts base y along world z.
    chain.set_base_pose(Isometry3::new(
        Vector3::zeros(),
        Vector3::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
    ));
    gravity(&chain, &mut ws, &[0.0, 0.0]).unwrap();
    let g1 = (2.0 * 0.15 + 1.0 * 0.3) * 9.81 + 1.0 * 0.15 * 9.81;
    assert!(
        (ws.gravity_torque[0] - g1).abs() < 1e-12,
        "{}",
        ws.gravity_torque[0]
    );
    // Scaling inertias scales G and M; a bad factor is refused and changes nothing.
    crba(&chain, &mut ws, &[0.3, -0.4]).unwrap();
    let m_before = ws.mass_matrix.clone();
    chain.scale_body_inertias(2.0).unwrap();
    gravity(&chain, &mut ws, &[0.0, 0.0]).unwrap();
    assert!((ws.gravity_torque[0] - 2.0 * g1).abs() < 1e-12);
    crba(&chain, &mut ws, &[0.3, -0.4]).unwrap();
    assert!((&ws.mass_matrix - m_before * 2.0).norm() < 1e-14);
    assert!(chain.scale_body_inertias(-1.0).is_err());
    assert!(chain.scale_body_inertias(f64::NAN).is_err());
    assert!(chain.scale_body_inertias(0.0).is_err());
    assert!(chain.scale_body_inertias(f64::INFINITY).is_err());
    assert!((chain.total_mass() - 6.0).abs() < 1e-12);
}

#[test]
fn inputs_are_checked() {
    let chain =
        Chain::from_urdf_file(repo().join("robots/two_link.urdf"), "base_link", "tool").unwrap();
    let mut ws = Workspace::new(&chain);
    let e = crba(&chain, &mut ws, &[0.0]).unwrap_err();
    assert!(
        matches!(
            e,
            coop_dynamics::DynamicsError::Input(coop_dynamics::InputError::WrongLength {
                what: "q",
                got: 1,
                expected: 2
            })
        ),
        "{e:?}"
    );
    let e = coop_dynamics::rnea(
        &chain,
        &mut ws,
        &[0.0, 0.0],
        &[0.0, f64::INFINITY],
        &[0.0, 0.0],
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            coop_dynamics::DynamicsError::Input(coop_dynamics::InputError::NotFinite {
                what: "qd",
                index: 1,
                ..
            })
        ),
        "{e:?}"
    );
    let other = Chain::from_urdf_file(
        repo().join("robots/panda.urdf"),
        "panda_link0",
        "panda_hand",
    )
    .unwrap();
    let e = crba(&other, &mut ws, &[0.0; 7]).unwrap_err();
    assert!(
        matches!(
            e,
            coop_dynamics::DynamicsError::WorkspaceMismatch {
                workspace: 2,
                chain: 7
            }
        ),
        "{e:?}"
    );
}

#[test]
fn aba_refuses_a_joint_that_moves_no_inertia() {
    let xml = r#"<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let chain = Chain::from_urdf_str(xml, "a", "b").unwrap();
    let mut ws = Workspace::new(&chain);
    let e = coop_dynamics::aba(&chain, &mut ws, &[0.0], &[0.0], &[1.0]).unwrap_err();
    assert!(
        matches!(
            e,
            coop_dynamics::DynamicsError::SingularInertia { index: 0, .. }
        ),
        "{e:?}"
    );
}

#[test]
fn body_poses_are_the_child_link_frames() {
    // Each body pose must equal the tip pose of the chain that ends at that body's link, on arms
    // whose axes are not +z (ur5: y axes; mixed: skew and −x axes).
    let cases = [
        ("robots/ur5.urdf", "base_link", "tool0"),
        ("tests/fixtures/urdf/mixed.urdf", "base_link", "tool"),
        ("robots/panda.urdf", "panda_link0", "panda_hand"),
    ];
    for (file, base, tip) in cases {
        let mut chain = Chain::from_urdf_file(repo().join(file), base, tip).unwrap();
        let pose = Isometry3::new(Vector3::new(0.2, 0.1, -0.3), Vector3::new(-0.4, 0.3, 0.9));
        chain.set_base_pose(pose);
        let n = chain.dof();
        let q: Vec<f64> = (0..n).map(|i| 0.7 - 0.3 * i as f64).collect();
        let mut ws = Workspace::new(&chain);
        forward_kinematics(&chain, &mut ws, &q).unwrap();
        for i in 0..n {
            let link = &chain.body_link_names()[i];
            let mut sub = Chain::from_urdf_file(repo().join(file), base, link).unwrap();
            sub.set_base_pose(pose);
            assert_eq!(sub.dof(), i + 1);
            let mut wsub = Workspace::new(&sub);
            forward_kinematics(&sub, &mut wsub, &q[..=i]).unwrap();
            let (a, b) = (ws.body_poses[i], wsub.tip_pose);
            assert!(
                (a.translation.vector - b.translation.vector).norm() < 1e-14,
                "{file} {link}"
            );
            assert!(a.rotation.angle_to(&b.rotation) < 1e-14, "{file} {link}");
        }
    }
}

#[test]
fn joint_axes_are_the_urdf_axes_normalised() {
    let ur5 = Chain::from_urdf_file(repo().join("robots/ur5.urdf"), "base_link", "tool0").unwrap();
    let expected = [
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
    ];
    for (i, e) in expected.iter().enumerate() {
        let a = ur5.joint_axis(i).unwrap();
        assert!((a - Vector3::from(*e)).norm() < 1e-15, "joint {i}: {a:?}");
    }
    assert!(ur5.joint_axis(6).is_none());
    // A tilted, unnormalised axis: the unit vector along it.
    let mixed = Chain::from_urdf_file(
        repo().join("tests/fixtures/urdf/mixed.urdf"),
        "base_link",
        "tool",
    )
    .unwrap();
    for i in 0..mixed.dof() {
        let a = mixed.joint_axis(i).unwrap();
        assert!((a.norm() - 1.0).abs() < 1e-15, "joint {i}: {a:?}");
    }
}

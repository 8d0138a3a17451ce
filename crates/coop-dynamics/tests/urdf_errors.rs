//! Every error path of the URDF loader, and the cases that must load.
use coop_dynamics::{Chain, UrdfError};

/// A valid arm (`support/urdf_errors_arm.urdf`): world → (fixed) base → j1 → l1 → j2 → l2 →
/// (fixed) tool, a side branch off l1 (sensor, fixed + revolute), a branch off the world root
/// (ignored), and a mimic finger below the tip.
const ARM: &str = include_str!("support/urdf_errors_arm.urdf");

fn load(xml: &str) -> Result<Chain, UrdfError> {
    Chain::from_urdf_str(xml, "base", "tool")
}

/// `ARM` with `from` replaced by `to` (which must occur exactly once).
fn arm_with(from: &str, to: &str) -> String {
    assert_eq!(
        ARM.matches(from).count(),
        1,
        "'{from}' must occur once in ARM"
    );
    ARM.replace(from, to)
}

/// `ARM` with extra elements before `</robot>`.
fn arm_plus(extra: &str) -> String {
    ARM.replace("</robot>", &format!("{extra}\n</robot>"))
}

fn err(xml: &str) -> UrdfError {
    match load(xml) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    }
}

fn assert_names(e: &UrdfError, names: &[&str]) {
    let msg = e.to_string();
    for n in names {
        assert!(msg.contains(n), "message '{msg}' does not name '{n}'");
    }
}

#[test]
fn the_test_arm_loads() {
    let chain = load(ARM).unwrap();
    assert_eq!(chain.joint_names(), ["j1", "j2"]);
    // l1 + sensor lumped into body 1; l2 + finger into body 2; `loose` is ignored.
    assert!((chain.total_mass() - (1.0 + 0.2 + 0.5 + 0.05)).abs() < 1e-15);
}

#[test]
fn mimic_on_chain() {
    let e = err(&arm_with(
        r#"<axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/>"#,
        r#"<axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/>
    <mimic joint="j1" multiplier="2" offset="0"/>"#,
    ));
    assert!(
        matches!(&e, UrdfError::MimicOnChain { joint, mimicked } if joint == "j2" && mimicked == "j1"),
        "{e:?}"
    );
    assert_names(&e, &["j2", "j1"]);
}

#[test]
fn planar_spherical_floating_on_chain() {
    for kind in ["planar", "spherical", "floating"] {
        let e = err(&arm_with(
            r#"<joint name="j2" type="revolute">"#,
            &format!(r#"<joint name="j2" type="{kind}">"#),
        ));
        assert!(
            matches!(&e, UrdfError::UnsupportedJoint { joint, kind: k } if joint == "j2" && *k == kind),
            "{e:?}"
        );
        assert_names(&e, &["j2", kind]);
    }
}

#[test]
fn unknown_links_in_joints() {
    let e = err(&arm_with(
        r#"<parent link="l1"/><child link="l2"/>"#,
        r#"<parent link="l9"/><child link="l2"/>"#,
    ));
    assert!(
        matches!(&e, UrdfError::UnknownLink { joint, link, role } if joint == "j2" && link == "l9" && *role == "parent"),
        "{e:?}"
    );
    let e = err(&arm_plus(
        r#"<joint name="dangling" type="fixed"><parent link="l2"/><child link="ghost"/></joint>"#,
    ));
    assert!(
        matches!(&e, UrdfError::UnknownLink { joint, link, role } if joint == "dangling" && link == "ghost" && *role == "child"),
        "{e:?}"
    );
    assert_names(&e, &["dangling", "ghost"]);
}

#[test]
fn missing_base_or_tip() {
    let e = Chain::from_urdf_str(ARM, "nobase", "tool").unwrap_err();
    assert!(
        matches!(&e, UrdfError::NoSuchLink { link, role, .. } if link == "nobase" && *role == "base"),
        "{e:?}"
    );
    let e = Chain::from_urdf_str(ARM, "base", "notip").unwrap_err();
    assert!(
        matches!(&e, UrdfError::NoSuchLink { link, role, .. } if link == "notip" && *role == "tip"),
        "{e:?}"
    );
    assert_names(&e, &["notip"]);
    // The message lists the links there are, as `coop inspect` does.
    assert_names(&e, &["its links: world, base, l1"]);
}

/// An entity bomb ("billion laughs") is refused before any parsing, with a message naming the DTD
/// and the entities; a DOCTYPE without an internal subset is harmless and accepted.
#[test]
fn entity_bomb_is_refused_naming_the_dtd() {
    let bomb = ARM.replace(
        "<!-- test arm -->",
        "<!DOCTYPE robot [\n <!ENTITY a \"aaaaaaaaaa\">\n <!ENTITY b \"&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;\">\n <!ENTITY c \"&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;\">\n]>",
    ).replace("<robot name=\"arm\">", "<robot name=\"&c;\">");
    let e = err(&bomb);
    assert!(
        matches!(&e, UrdfError::DtdNotSupported { doctype, entity: true } if doctype == "robot"),
        "{e:?}"
    );
    assert_names(&e, &["DTD", "<!DOCTYPE robot", "<!ENTITY>"]);
    let plain = ARM.replace("<!-- test arm -->", "<!DOCTYPE robot>");
    assert_eq!(load(&plain).unwrap().dof(), 2);
}

#[test]
fn tip_not_below_base() {
    // Tip above the base.
    let e = Chain::from_urdf_str(ARM, "l1", "world").unwrap_err();
    assert!(
        matches!(&e, UrdfError::TipNotBelowBase { base, tip } if base == "l1" && tip == "world"),
        "{e:?}"
    );
    // Tip on another branch.
    let e = Chain::from_urdf_str(ARM, "l2", "sensor").unwrap_err();
    assert!(matches!(&e, UrdfError::TipNotBelowBase { .. }), "{e:?}");
    assert_names(&e, &["l2", "sensor"]);
}

#[test]
fn cycles() {
    // A joint from a link to itself.
    let e = err(&arm_plus(
        r#"<joint name="selfie" type="fixed"><parent link="sensor"/><child link="sensor"/></joint>"#,
    ));
    assert!(
        matches!(&e, UrdfError::Cycle { link, joint } if link == "sensor" && joint == "selfie"),
        "{e:?}"
    );
    // A longer cycle: a <- b <- c <- a, detached from the rest.
    let e = err(&arm_plus(
        r#"<link name="a"/><link name="b"/><link name="c"/>
        <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
        <joint name="ca" type="fixed"><parent link="c"/><child link="a"/></joint>"#,
    ));
    assert!(matches!(&e, UrdfError::Cycle { .. }), "{e:?}");
    assert_names(&e, &["cycle"]);
}

#[test]
fn link_with_two_parents() {
    let e = err(&arm_plus(
        r#"<joint name="second_parent" type="fixed"><parent link="l2"/><child link="sensor"/></joint>"#,
    ));
    assert!(
        matches!(&e, UrdfError::TwoParents { link, first, second }
            if link == "sensor" && first == "sensor_joint" && second == "second_parent"),
        "{e:?}"
    );
    assert_names(&e, &["sensor", "sensor_joint", "second_parent"]);
}

#[test]
fn duplicate_names() {
    let e = err(&arm_plus(r#"<link name="l2"/>"#));
    assert!(
        matches!(&e, UrdfError::DuplicateLink { link } if link == "l2"),
        "{e:?}"
    );
    let e = err(&arm_plus(
        r#"<link name="extra"/><joint name="j1" type="fixed"><parent link="l2"/><child link="extra"/></joint>"#,
    ));
    assert!(
        matches!(&e, UrdfError::DuplicateJoint { joint } if joint == "j1"),
        "{e:?}"
    );
    assert_names(&e, &["j1"]);
}

#[test]
fn root_element_is_not_robot() {
    let xml = ARM
        .replace("<robot name=\"arm\">", "<model name=\"arm\">")
        .replace("</robot>", "</model>");
    let e = err(&xml);
    assert!(
        matches!(&e, UrdfError::RootNotRobot { found } if found == "model"),
        "{e:?}"
    );
    let e = err("just text");
    assert!(
        matches!(&e, UrdfError::RootNotRobot { found } if found.is_empty()),
        "{e:?}"
    );
}

#[test]
fn malformed_xml_is_a_parse_error() {
    let e = err("<robot name=\"x\"><link name=\"a\"></robot>");
    assert!(matches!(&e, UrdfError::Parse { .. }), "{e:?}");
}

#[test]
fn zero_axis_on_a_moving_joint() {
    let e = err(&arm_with(
        r#"<axis xyz="0 1 0"/>
    <limit lower="-2""#,
        r#"<axis xyz="0 0 0"/>
    <limit lower="-2""#,
    ));
    assert!(
        matches!(&e, UrdfError::ZeroAxis { joint, .. } if joint == "j2"),
        "{e:?}"
    );
    assert_names(&e, &["j2"]);
    // A zero axis on a locked (off-chain) joint is irrelevant.
    let xml = arm_with(
        r#"<axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04""#,
        r#"<axis xyz="0 0 0"/>
    <limit lower="0" upper="0.04""#,
    );
    load(&xml).unwrap();
}

#[test]
fn non_finite_joint_numbers() {
    let cases = [
        (
            r#"<origin xyz="0 0 0.3" rpy="0 0 0"/>"#,
            r#"<origin xyz="0 nan 0.3" rpy="0 0 0"/>"#,
            "origin xyz",
        ),
        (
            r#"<origin xyz="0 0 0.3" rpy="0 0 0"/>"#,
            r#"<origin xyz="0 0 0.3" rpy="0 inf 0"/>"#,
            "origin rpy",
        ),
        (
            r#"<axis xyz="0 1 0"/>
    <limit lower="-2""#,
            r#"<axis xyz="0 NaN 0"/>
    <limit lower="-2""#,
            "axis",
        ),
    ];
    for (from, to, field) in cases {
        let e = err(&arm_with(from, to));
        assert!(
            matches!(&e, UrdfError::JointNotFinite { joint, field: f, .. } if joint == "j2" && *f == field),
            "{e:?}"
        );
        assert_names(&e, &["j2", field]);
    }
    // A fixed joint on the chain.
    let e = err(&arm_with(
        r#"<origin xyz="0 0 0.2" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>"#,
        r#"<origin xyz="0 0 -inf" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>"#,
    ));
    assert!(
        matches!(&e, UrdfError::JointNotFinite { joint, .. } if joint == "tool_joint"),
        "{e:?}"
    );
    // A NaN limit.
    let e = err(&arm_with(
        r#"<axis xyz="0 1 0"/>
    <limit lower="-2" upper="2""#,
        r#"<axis xyz="0 1 0"/>
    <limit lower="-2" upper="nan""#,
    ));
    assert!(
        matches!(&e, UrdfError::JointNotFinite { joint, field, .. } if joint == "j2" && *field == "limit upper"),
        "{e:?}"
    );
}

/// The `<inertial>` block of l2.
const L2_INERTIAL: &str = r#"<mass value="0.5"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.002"/>"#;

/// `ARM` with l2's inertia tensor replaced by `[ixx, ixy, ixz, iyy, iyz, izz]` (its mass kept).
fn arm_with_l2_inertia([ixx, ixy, ixz, iyy, iyz, izz]: [&str; 6]) -> String {
    arm_with(
        L2_INERTIAL,
        &format!(
            r#"<mass value="0.5"/>
      <inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/>"#
        ),
    )
}

#[test]
fn non_finite_link_numbers() {
    let cases = [
        (
            arm_with(r#"<mass value="0.5"/>"#, r#"<mass value="nan"/>"#),
            "mass",
        ),
        (
            arm_with_l2_inertia(["0.004", "inf", "0", "0.004", "0", "0.002"]),
            "inertia",
        ),
    ];
    for (xml, field) in cases {
        let e = err(&xml);
        assert!(
            matches!(&e, UrdfError::LinkNotFinite { link, field: f, .. } if link == "l2" && *f == field),
            "{e:?}"
        );
        assert_names(&e, &["l2", field]);
    }
    let e = err(&arm_with(
        r#"<origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="0.5"/>"#,
        r#"<origin xyz="0 0 0.1" rpy="nan 0 0"/>
      <mass value="0.5"/>"#,
    ));
    assert!(
        matches!(&e, UrdfError::LinkNotFinite { link, field, .. } if link == "l2" && *field == "inertial origin rpy"),
        "{e:?}"
    );
}

#[test]
fn negative_mass() {
    let e = err(&arm_with(
        r#"<mass value="0.5"/>"#,
        r#"<mass value="-0.5"/>"#,
    ));
    assert!(
        matches!(&e, UrdfError::NegativeMass { link, mass } if link == "l2" && *mass == -0.5),
        "{e:?}"
    );
    assert_names(&e, &["l2"]);
}

#[test]
fn inertia_not_positive_definite() {
    // Negative diagonal.
    let e = err(&arm_with_l2_inertia([
        "-0.004", "0", "0", "0.004", "0", "0.002",
    ]));
    assert!(
        matches!(&e, UrdfError::InertiaNotPositiveDefinite { link, .. } if link == "l2"),
        "{e:?}"
    );
    // Positive diagonal, indefinite through the products of inertia.
    let e = err(&arm_with_l2_inertia([
        "0.004", "0.005", "0", "0.004", "0", "0.006",
    ]));
    assert!(
        matches!(&e, UrdfError::InertiaNotPositiveDefinite { link, .. } if link == "l2"),
        "{e:?}"
    );
    assert_names(&e, &["l2", "positive definite"]);
}

#[test]
fn inertia_breaks_triangle_inequality() {
    let e = err(&arm_with_l2_inertia([
        "0.001", "0", "0", "0.001", "0", "0.005",
    ]));
    assert!(
        matches!(&e, UrdfError::InertiaTriangleInequality { link, .. } if link == "l2"),
        "{e:?}"
    );
    assert_names(&e, &["l2", "triangle"]);
    // Equality (a planar lamina) is physical and loads.
    load(&arm_with_l2_inertia([
        "0.001", "0", "0", "0.002", "0", "0.003",
    ]))
    .unwrap();
}

#[test]
fn lumped_links_are_validated() {
    // The sensor off l1 and the finger below the tip are lumped in: their data is checked.
    let e = err(&arm_with(r#"<mass value="0.2"/>"#, r#"<mass value="-1"/>"#));
    assert!(
        matches!(&e, UrdfError::NegativeMass { link, .. } if link == "sensor"),
        "{e:?}"
    );
    let e = err(&arm_with(
        r#"<inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>"#,
        r#"<inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.0001"/>"#,
    ));
    assert!(
        matches!(&e, UrdfError::InertiaTriangleInequality { link, .. } if link == "finger"),
        "{e:?}"
    );
    // The origin of a lumped joint places the lumped link.
    let e = err(&arm_with(
        r#"<origin xyz="0.05 0 0.1" rpy="0 0 0"/>"#,
        r#"<origin xyz="0.05 nan 0.1" rpy="0 0 0"/>"#,
    ));
    assert!(
        matches!(&e, UrdfError::JointNotFinite { joint, .. } if joint == "sensor_joint"),
        "{e:?}"
    );
}

#[test]
fn ignored_branches_are_not_validated() {
    // `loose` hangs off the root, not below the base: bad data there does not matter.
    let xml = arm_with(
        r#"<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#,
        r#"<inertia ixx="-5" ixy="nan" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#,
    );
    load(&xml).unwrap();
    // A planar joint off the chain is locked and lumped, not an error.
    let xml = arm_with(
        r#"<joint name="sensor_joint" type="fixed">"#,
        r#"<joint name="sensor_joint" type="planar">"#,
    );
    load(&xml).unwrap();
}

#[test]
fn base_equal_to_tip_is_a_chain_without_joints() {
    let chain = Chain::from_urdf_str(ARM, "l1", "l1").unwrap();
    assert_eq!(chain.dof(), 0);
    assert_eq!(chain.total_mass(), 0.0);
}

#[test]
fn file_errors_name_the_file() {
    let e = Chain::from_urdf_file("/nonexistent/arm.urdf", "base", "tool").unwrap_err();
    assert!(matches!(&e, UrdfError::Io { .. }), "{e:?}");
    assert_names(&e, &["/nonexistent/arm.urdf"]);
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("coop-dynamics-test");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.urdf");
    std::fs::write(
        &path,
        arm_with(r#"<mass value="0.5"/>"#, r#"<mass value="-0.5"/>"#),
    )
    .unwrap();
    let e = Chain::from_urdf_file(&path, "base", "tool").unwrap_err();
    assert!(
        matches!(e.root_cause(), UrdfError::NegativeMass { link, .. } if link == "l2"),
        "{e:?}"
    );
    assert_names(&e, &["bad.urdf", "l2"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

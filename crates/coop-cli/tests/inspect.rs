//! `coop inspect` on the shipped URDFs.

use crate::common;
use common::{coop, repo};

fn robot(name: &str) -> String {
    repo().join("robots").join(name).display().to_string()
}

#[test]
fn two_link_tree_chain_and_masses() {
    let o = coop(&["inspect", &robot("two_link.urdf")]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("4 links, 3 joints (2 not fixed), total mass 3 kg"),
        "{out}"
    );
    assert!(
        out.contains("└─ joint1 [revolute, axis (0, 0, 1)] → link1  2 kg"),
        "{out}"
    );
    assert!(out.contains("tool_joint [fixed] → tool  massless"), "{out}");
    assert!(
        out.contains("chain base_link → tool: 2 moving joints, mass of the moving bodies 3 kg"),
        "{out}"
    );
    let j1 = out
        .lines()
        .find(|l| l.trim_start().starts_with("0   joint1"))
        .expect(&out);
    for f in ["revolute", "-3.1416", "3.1416", "100", "10"] {
        assert!(j1.contains(f), "{j1}");
    }
    assert!(out.contains("com (0.15, 0, 0)"), "{out}");
}

#[test]
fn panda_needs_a_tip_and_lumps_the_hand() {
    let o = coop(&["inspect", &robot("panda.urdf")]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    assert!(
        out.contains("no chain shown: pass --base LINK --tip LINK"),
        "{out}"
    );
    assert!(
        out.contains("leaves: panda_hand_tcp, panda_leftfinger, panda_rightfinger"),
        "{out}"
    );
    let o = coop(&[
        "inspect",
        &robot("panda.urdf"),
        "--base",
        "panda_link0",
        "--tip",
        "panda_hand_tcp",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    assert!(out.contains("7 moving joints"), "{out}");
    // The hand (0.73 kg) and fingers (2 × 0.015 kg) are lumped into link 7 (0.7355 kg).
    let l7 = out
        .lines()
        .find(|l| l.contains("6   panda_link7"))
        .expect(&out);
    assert!(l7.contains("1.4955 kg"), "{l7}");
}

#[test]
fn unknown_link_names_the_links() {
    let o = coop(&["inspect", &robot("two_link.urdf"), "--tip", "hand"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err.contains("--tip hand: no link of that name")
            && err.contains("links: base_link, link1, link2, tool"),
        "{err}"
    );
    let o = coop(&["inspect", "/no/such.urdf"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("/no/such.urdf"), "{err}");
}

/// `--json` prints what the text shows as one JSON object.
#[test]
fn json_has_links_joints_and_the_chain() {
    let o = coop(&["inspect", &robot("two_link.urdf"), "--json"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("one JSON object");
    assert_eq!(v["total_mass"], 3.0);
    let links: Vec<&str> = v["links"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["name"].as_str().unwrap())
        .collect();
    assert_eq!(links, ["base_link", "link1", "link2", "tool"]);
    assert_eq!(v["joints"].as_array().unwrap().len(), 3);
    assert_eq!(v["joints"][0]["type"], "revolute");
    let c = &v["chain"];
    assert_eq!(c["base"], "base_link");
    assert_eq!(c["tip"], "tool");
    assert_eq!(c["dof"], 2);
    assert_eq!(c["joints"][0]["name"], "joint1");
    assert_eq!(c["joints"][0]["effort"], 100.0);
    assert_eq!(c["bodies"][0]["com"][0], 0.15);
    // Without a chain to show (several leaves), `chain` is null and the leaves are listed.
    let o = coop(&["inspect", &robot("panda.urdf"), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&String::from_utf8_lossy(&o.stdout)).unwrap();
    assert!(v["chain"].is_null());
    assert_eq!(v["leaves"].as_array().unwrap().len(), 3);
}

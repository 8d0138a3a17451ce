//! Fuzzing the URDF loader (docs/reliability.md, "Fuzzing"): structure-aware mutations of the
//! shipped URDFs (attribute values replaced by extreme or malformed ones, lines deleted or
//! duplicated, elements inserted, bytes changed, the text cut) must give a chain or an error —
//! never a panic — and a chain that loads must evaluate (CRBA, RNEA, ABA, Jacobian) to a result or
//! an error.
//!
//! `cargo test -p coop-dynamics --test integration fuzz_urdf::` runs 256 cases;
//! `COOP_FUZZ_CASES=1000000 cargo test --release --workspace --test integration fuzz_urdf::` runs a
//! million. A failing case is shrunk and kept by
//! proptest in tests/fuzz_urdf.proptest-regressions (committed: every crash found stays a
//! regression case).
use coop_dynamics::{aba, crba, jacobian, rnea, Chain, Workspace};
use coop_testkit::fuzz::{self, apply_text, Edit};
use nalgebra::DVector;
use proptest::prelude::*;

/// Values an attribute may be given.
const VALUES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1e-320",
    "-1",
    "1e300",
    "",
    "1 2",
    "a",
    "0 0 0",
    "nan nan nan",
    "1e308 1e308 1e308",
    "0 0 1e-300",
    "-1 0 0",
    "base_link",
    "tool",
];

/// Text an edit may insert.
const SNIPPETS: &[&str] = &[
    "<link name=\"base_link\"/>",
    "<link name=\"tool\"/>",
    "<joint name=\"loop\" type=\"revolute\"><parent link=\"tool\"/><child link=\"base_link\"/><axis xyz=\"0 0 1\"/></joint>",
    "<joint name=\"j\" type=\"planar\"><parent link=\"base_link\"/><child link=\"x\"/></joint>",
    "<!DOCTYPE robot [<!ENTITY a \"aaaa\">]>",
    "<robot name=\"r\">",
    "</robot>",
    "&amp;&lt;",
    "<inertial><mass value=\"-1\"/><inertia ixx=\"-1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial>",
    "<!--",
    "<?xml version=\"1.0\"?>",
    "\u{0}",
    "<axis xyz=\"0 0 0\"/>",
    "<limit effort=\"nan\" velocity=\"-1\" lower=\"1\" upper=\"-1\"/>",
];

/// The byte ranges of the attribute values (between the quotes of `name="..."`).
fn values(text: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let b = text.as_bytes();
    let mut i = 0;
    while i + 1 < b.len() {
        if b[i] == b'=' && b[i + 1] == b'"' {
            if let Some(len) = text[i + 2..].find('"') {
                out.push((i + 2, i + 2 + len));
                i += 2 + len;
            }
        }
        i += 1;
    }
    out
}

fn shipped() -> Vec<(String, &'static str, &'static str)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    [
        ("robots/two_link.urdf", "base_link", "tool"),
        ("robots/ur5.urdf", "base_link", "tool0"),
        ("tests/fixtures/urdf/mixed.urdf", "base_link", "tool"),
    ]
    .iter()
    .map(|&(f, b, t)| (std::fs::read_to_string(root.join(f)).unwrap(), b, t))
    .collect()
}

/// Loads and, when it loads, evaluates: any result but a panic is fine.
fn exercise(xml: &str, base: &str, tip: &str) {
    let Ok(chain) = Chain::from_urdf_str(xml, base, tip) else {
        return;
    };
    let n = chain.dof();
    let mut ws = Workspace::new(&chain);
    let q = DVector::from_element(n, 0.3);
    let qd = DVector::from_element(n, -0.2);
    let _ = crba(&chain, &mut ws, q.as_slice());
    let _ = rnea(&chain, &mut ws, q.as_slice(), qd.as_slice(), qd.as_slice());
    let _ = aba(&chain, &mut ws, q.as_slice(), qd.as_slice(), qd.as_slice());
    let _ = jacobian(&chain, &mut ws, q.as_slice());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: fuzz::cases(256), ..ProptestConfig::default() })]

    #[test]
    fn mutated_urdfs_load_or_fail_cleanly(
        which in 0usize..3,
        edits in prop::collection::vec(fuzz::edit(VALUES, SNIPPETS), 1..6),
    ) {
        let urdfs = shipped_cached();
        let (text, base, tip) = &urdfs[which];
        let xml = apply_text(text, &edits, values);
        exercise(&xml, base, tip);
    }
}

fn shipped_cached() -> &'static [(String, &'static str, &'static str)] {
    static URDFS: std::sync::OnceLock<Vec<(String, &'static str, &'static str)>> =
        std::sync::OnceLock::new();
    URDFS.get_or_init(shipped)
}

/// The mutations do reach the loader's error paths (a fuzzer whose inputs all fail to parse, or
/// all load, tests little): over a fixed sample, some mutants load and some are refused.
#[test]
fn mutants_both_load_and_fail() {
    let urdfs = shipped_cached();
    let (text, base, tip) = &urdfs[0];
    let (mut ok, mut err) = (0, 0);
    for i in 0..200usize {
        let v = VALUES[i % VALUES.len()];
        let xml = apply_text(text, &[Edit::Value(i * 7, v)], values);
        match Chain::from_urdf_str(&xml, base, tip) {
            Ok(_) => ok += 1,
            Err(_) => err += 1,
        }
    }
    assert!(ok > 10 && err > 10, "{ok} loaded, {err} refused");
}

//! `coop dynamics`: M, C, G, τ, tip pose and Jacobian at one state.
use std::fmt::Write as _;

use clap::Args;
use coop_dynamics::{coriolis_matrix, crba, gravity, jacobian, rnea, Chain, Workspace};
use nalgebra::{DMatrix, Vector3};
use serde_json::{json, Value};

use super::{joints_description, ChainArgs};
use crate::error::CliError;
use crate::output::{ordered_json_object, print};
use crate::vectors::parse_sized;

/// Arguments of `coop dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsArgs {
    #[command(flatten)]
    pub chain: ChainArgs,
    /// Joint positions, comma-separated, base → tip ("" for a chain without joints).
    #[arg(long, value_name = "q1,q2,…", allow_hyphen_values = true)]
    pub q: String,
    /// Joint velocities (default: zeros).
    #[arg(long, value_name = "qd1,qd2,…", allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// Joint accelerations for τ (default: zeros).
    #[arg(long, value_name = "qdd1,qdd2,…", allow_hyphen_values = true)]
    pub qdd: Option<String>,
    /// Gravity in the base link's frame (default: 0,0,-9.81).
    #[arg(long, value_name = "gx,gy,gz", allow_hyphen_values = true)]
    pub gravity: Option<String>,
    /// Print exactly one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The results of `coop dynamics`, all in the base link's frame.
pub struct DynamicsReport {
    pub joints: Vec<String>,
    pub mass_matrix: DMatrix<f64>,
    pub coriolis: DMatrix<f64>,
    pub gravity: Vec<f64>,
    pub tau: Vec<f64>,
    pub pose: DMatrix<f64>,
    pub jacobian: DMatrix<f64>,
}

/// Loads the chain, checks the inputs and evaluates everything.
pub fn evaluate(args: &DynamicsArgs) -> Result<DynamicsReport, CliError> {
    let mut chain = args.chain.load()?;
    let n = chain.dof();
    let what = joints_description(&chain);
    let q = parse_sized("--q", &args.q, n, &what)?;
    let zeros = vec![0.0; n];
    let qd = match &args.qd {
        Some(t) => parse_sized("--qd", t, n, &what)?,
        None => zeros.clone(),
    };
    let qdd = match &args.qdd {
        Some(t) => parse_sized("--qdd", t, n, &what)?,
        None => zeros,
    };
    if let Some(t) = &args.gravity {
        let g = parse_sized("--gravity", t, 3, "gx,gy,gz in the base link's frame")?;
        chain.set_gravity(Vector3::new(g[0], g[1], g[2]));
    }
    // The base pose stays the identity, so world = base frame.
    let mut ws = Workspace::new(&chain);
    crba(&chain, &mut ws, &q)?;
    coriolis_matrix(&chain, &mut ws, &q, &qd)?;
    gravity(&chain, &mut ws, &q)?;
    rnea(&chain, &mut ws, &q, &qd, &qdd)?;
    jacobian(&chain, &mut ws, &q)?;
    let h = ws.tip_pose.to_homogeneous();
    let outputs: [(&str, &[f64]); 6] = [
        ("M", ws.mass_matrix.as_slice()),
        ("C", ws.coriolis.as_slice()),
        ("G", ws.gravity_torque.as_slice()),
        ("tau", ws.tau.as_slice()),
        ("pose", h.as_slice()),
        ("jacobian", ws.jacobian.as_slice()),
    ];
    let bad: Vec<&str> = outputs
        .iter()
        .filter(|(_, v)| v.iter().any(|x| !x.is_finite()))
        .map(|(k, _)| *k)
        .collect();
    if !bad.is_empty() {
        return Err(CliError::Overflow {
            what: bad.join(", "),
            links: largest_inertias(&chain),
        });
    }
    Ok(DynamicsReport {
        joints: chain.joint_names().to_vec(),
        mass_matrix: ws.mass_matrix.clone(),
        coriolis: ws.coriolis.clone(),
        gravity: ws.gravity_torque.as_slice().to_vec(),
        tau: ws.tau.as_slice().to_vec(),
        pose: DMatrix::from_fn(4, 4, |i, j| h[(i, j)]),
        jacobian: ws.jacobian.clone(),
    })
}

/// "link2 (1.0e300), link1 (2.0e0)": the moving bodies by their largest inertial parameter
/// (|mass|, |m c| or |I| entry), largest first, at most three.
fn largest_inertias(chain: &Chain) -> String {
    let mut v: Vec<(String, f64)> = chain
        .body_link_names()
        .iter()
        .enumerate()
        .filter_map(|(i, name)| {
            let b = chain.body_inertia(i)?;
            let m = b
                .first_moment
                .iter()
                .chain(b.rotational.iter())
                .fold(b.mass.abs(), |a, x| a.max(x.abs()));
            Some((name.clone(), m))
        })
        .collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1));
    v.iter()
        .take(3)
        .map(|(n, m)| format!("{n} ({m:.1e})"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| json!((0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>()))
            .collect(),
    )
}

impl DynamicsReport {
    /// The JSON object `{"joints", "M", "C", "G", "tau", "pose", "jacobian"}`, keys in that order.
    pub fn to_json(&self) -> String {
        ordered_json_object(&[
            ("joints", json!(self.joints)),
            ("M", rows(&self.mass_matrix)),
            ("C", rows(&self.coriolis)),
            ("G", json!(self.gravity)),
            ("tau", json!(self.tau)),
            ("pose", rows(&self.pose)),
            ("jacobian", rows(&self.jacobian)),
        ])
    }

    /// A readable table.
    pub fn to_table(&self) -> String {
        let mut s = String::new();
        let joints = if self.joints.is_empty() {
            "(none)".to_string()
        } else {
            self.joints.join(", ")
        };
        let _ = writeln!(s, "joints (base → tip): {joints}");
        let matrix = |s: &mut String, title: &str, m: &DMatrix<f64>| {
            let _ = writeln!(s, "\n{title}");
            if m.ncols() == 0 {
                let _ = writeln!(s, "  (empty)");
            }
            for i in 0..m.nrows() {
                if m.ncols() == 0 {
                    break;
                }
                let row: Vec<String> = (0..m.ncols())
                    .map(|j| format!("{:>13.6}", m[(i, j)]))
                    .collect();
                let _ = writeln!(s, "  {}", row.join(" "));
            }
        };
        let column = |s: &mut String, title: &str, v: &[f64]| {
            let _ = writeln!(s, "\n{title}");
            if v.is_empty() {
                let _ = writeln!(s, "  (empty)");
            }
            for (name, x) in self.joints.iter().zip(v) {
                let _ = writeln!(s, "  {name:<24} {x:>13.6}");
            }
        };
        matrix(
            &mut s,
            "M(q): joint-space inertia [kg m², kg m, kg]",
            &self.mass_matrix,
        );
        matrix(&mut s, "C(q, qd): Coriolis matrix", &self.coriolis);
        column(&mut s, "G(q): gravity torques [N m or N]", &self.gravity);
        column(&mut s, "tau = M qdd + C qd + G [N m or N]", &self.tau);
        matrix(&mut s, "tip pose in the base frame (4×4)", &self.pose);
        matrix(
            &mut s,
            "tip Jacobian (rows: vx vy vz wx wy wz; base axes, at the tip origin)",
            &self.jacobian,
        );
        s
    }
}

/// Runs `coop dynamics`.
pub fn run(args: &DynamicsArgs) -> Result<(), CliError> {
    let report = evaluate(args)?;
    if args.json {
        print(&format!("{}\n", report.to_json()))
    } else {
        print(&report.to_table())
    }
}

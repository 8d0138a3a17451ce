//! `coop inspect URDF [--base L --tip L]`: the link tree of a URDF, the chain's joints (type, axis,
//! limits), the bodies' masses and the total mass.
//!
//! The tree and the joint axes are read with urdf-rs (what the file says); the chain section is the
//! [`Chain`] coop-dynamics builds (what a simulation uses: fixed joints merged, off-chain links
//! lumped into the body they hang from).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use coop_dynamics::{Chain, JointKind};
use serde::Serialize;

use crate::error::CliError;
use crate::output::print;

/// Arguments of `coop inspect`.
#[derive(Debug, Args)]
#[command(after_help = "\
Without --base/--tip the chain runs from the root link to the only leaf, when the tree has one leaf;
otherwise only the tree is shown, with the leaves to choose from.

Examples:
  coop inspect robots/two_link.urdf
  coop inspect robots/panda.urdf --base panda_link0 --tip panda_hand
  coop inspect robots/two_link.urdf --json")]
pub struct InspectArgs {
    /// URDF file.
    #[arg(value_name = "URDF")]
    pub urdf: PathBuf,
    /// Base link of the chain to show (default: the root link).
    #[arg(long, value_name = "LINK")]
    pub base: Option<String>,
    /// Tip link of the chain to show (default: the only leaf link, if there is one).
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
    /// Print what is shown as JSON (links, joints, and the chain's joints, limits and bodies).
    #[arg(long)]
    pub json: bool,
}

fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e-3 && v.abs() < 1e5 {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.3e}")
    }
}

fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| fmt_num(*x)).collect();
    format!("({})", parts.join(", "))
}

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), fmt_num)
}

/// One link of the URDF.
#[derive(Debug, Serialize)]
struct LinkInfo {
    name: String,
    /// Mass from `<inertial>`, kg (0 when massless).
    mass: f64,
}

/// One joint of the URDF, as the file says.
#[derive(Debug, Serialize)]
struct JointInfo {
    name: String,
    #[serde(rename = "type")]
    kind: &'static str,
    parent: String,
    child: String,
    /// Axis in the joint frame (none for fixed joints).
    axis: Option<[f64; 3]>,
}

/// One moving joint of the chain, with its limits (none: not given).
#[derive(Debug, Serialize)]
struct ChainJoint {
    name: String,
    #[serde(rename = "type")]
    kind: &'static str,
    axis: Option<[f64; 3]>,
    lower: Option<f64>,
    upper: Option<f64>,
    effort: Option<f64>,
    velocity: Option<f64>,
}

/// One body of the chain (off-chain links lumped in).
#[derive(Debug, Serialize)]
struct BodyInfo {
    link: String,
    mass: f64,
    /// Centre of mass in the link frame, m.
    com: [f64; 3],
}

/// The chain coop-dynamics builds base → tip.
#[derive(Debug, Serialize)]
struct ChainInfo {
    base: String,
    tip: String,
    dof: usize,
    moving_mass: f64,
    joints: Vec<ChainJoint>,
    bodies: Vec<BodyInfo>,
    /// Where the tip link sits in the last joint's frame, m.
    tip_offset: [f64; 3],
}

/// What `coop inspect` shows (`--json` prints it).
#[derive(Debug, Serialize)]
struct Inspection {
    robot: String,
    file: String,
    total_mass: f64,
    links: Vec<LinkInfo>,
    joints: Vec<JointInfo>,
    roots: Vec<String>,
    leaves: Vec<String>,
    /// None when no chain was asked for and the tree has several roots or leaves.
    chain: Option<ChainInfo>,
}

fn axis_of(j: &urdf_rs::Joint) -> Option<[f64; 3]> {
    let a = j.axis.xyz.0;
    (!matches!(j.joint_type, urdf_rs::JointType::Fixed)).then_some(a)
}

/// Runs `coop inspect`.
pub fn run(args: &InspectArgs) -> Result<(), CliError> {
    let ins = inspect(args)?;
    if args.json {
        let json = serde_json::to_string_pretty(&ins)
            .map_err(|e| CliError::Output(std::io::Error::other(e)))?;
        print(&(json + "\n"))?;
    } else {
        print(&text(&ins))?;
    }
    Ok(())
}

fn inspect(args: &InspectArgs) -> Result<Inspection, CliError> {
    let path = &args.urdf;
    let xml = coop_dynamics::read_text(path).map_err(|e| CliError::UrdfRead {
        path: path.clone(),
        message: e.to_string(),
    })?;
    coop_dynamics::check_urdf_document(&xml).map_err(|e| CliError::UrdfRead {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let robot = urdf_rs::read_from_string(&xml).map_err(|e| CliError::UrdfRead {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let links: Vec<LinkInfo> = robot
        .links
        .iter()
        .map(|l| LinkInfo {
            name: l.name.clone(),
            mass: l.inertial.mass.value,
        })
        .collect();
    let joints: Vec<JointInfo> = robot
        .joints
        .iter()
        .map(|j| JointInfo {
            name: j.name.clone(),
            kind: coop_dynamics::urdf_joint_type_name(&j.joint_type),
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            axis: axis_of(j),
        })
        .collect();
    let is_child = |l: &str| joints.iter().any(|j| j.child == l);
    let is_parent = |l: &str| joints.iter().any(|j| j.parent == l);
    let roots: Vec<String> = links
        .iter()
        .filter(|l| !is_child(&l.name))
        .map(|l| l.name.clone())
        .collect();
    let leaves: Vec<String> = links
        .iter()
        .filter(|l| !is_parent(&l.name))
        .map(|l| l.name.clone())
        .collect();
    for (option, l) in [("--base", &args.base), ("--tip", &args.tip)] {
        if let Some(l) = l {
            if !links.iter().any(|k| &k.name == l) {
                return Err(CliError::UnknownLink {
                    option,
                    link: l.clone(),
                    path: path.clone(),
                    available: links
                        .iter()
                        .map(|l| l.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            }
        }
    }
    let base = args
        .base
        .clone()
        .or_else(|| (roots.len() == 1).then(|| roots[0].clone()));
    let tip = args
        .tip
        .clone()
        .or_else(|| (leaves.len() == 1).then(|| leaves[0].clone()));
    let chain = match (base, tip) {
        (Some(base), Some(tip)) => {
            let chain = Chain::from_urdf_file(path, &base, &tip).map_err(CliError::from)?;
            Some(chain_info(&chain, &robot))
        }
        _ => None,
    };
    Ok(Inspection {
        robot: robot.name.clone(),
        file: path.display().to_string(),
        total_mass: links.iter().map(|l| l.mass).sum(),
        links,
        joints,
        roots,
        leaves,
        chain,
    })
}

fn chain_info(chain: &Chain, robot: &urdf_rs::Robot) -> ChainInfo {
    let joints = chain
        .joint_names()
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let urdf = robot.joints.iter().find(|j| &j.name == name);
            let kind = match urdf {
                Some(j) => coop_dynamics::urdf_joint_type_name(&j.joint_type),
                None => match chain.joint_kinds()[i] {
                    JointKind::Revolute => "revolute",
                    JointKind::Prismatic => "prismatic",
                },
            };
            let l = chain.joint_limits()[i];
            ChainJoint {
                name: name.clone(),
                kind,
                axis: urdf.map(|j| j.axis.xyz.0),
                lower: l.lower,
                upper: l.upper,
                effort: l.effort,
                velocity: l.velocity,
            }
        })
        .collect();
    let bodies = chain
        .body_link_names()
        .iter()
        .enumerate()
        .filter_map(|(i, link)| {
            chain.body_inertia(i).map(|b| {
                let com = b.com();
                BodyInfo {
                    link: link.clone(),
                    mass: b.mass,
                    com: [com.x, com.y, com.z],
                }
            })
        })
        .collect();
    let t = chain.tip_offset().translation.vector;
    ChainInfo {
        base: chain.base_link().to_string(),
        tip: chain.tip_link().to_string(),
        dof: chain.dof(),
        moving_mass: chain.total_mass(),
        joints,
        bodies,
        tip_offset: [t.x, t.y, t.z],
    }
}

/// The report for a person.
fn text(ins: &Inspection) -> String {
    let mut out = String::new();
    let moving = ins.joints.iter().filter(|j| j.kind != "fixed").count();
    let _ = writeln!(
        out,
        "robot `{}` ({}): {} links, {} joints ({} not fixed), total mass {} kg",
        ins.robot,
        ins.file,
        ins.links.len(),
        ins.joints.len(),
        moving,
        fmt_num(ins.total_mass)
    );
    // Tree: children by parent link.
    let mut children: BTreeMap<&str, Vec<&JointInfo>> = BTreeMap::new();
    for j in &ins.joints {
        children.entry(j.parent.as_str()).or_default().push(j);
    }
    let mass: BTreeMap<&str, f64> = ins
        .links
        .iter()
        .map(|l| (l.name.as_str(), l.mass))
        .collect();
    let link_mass = |l: &str| match mass.get(l) {
        Some(m) if *m > 0.0 => format!("{} kg", fmt_num(*m)),
        _ => "massless".into(),
    };
    out.push_str("\nlink tree (joint [type, axis in the joint frame] → child link, mass):\n");
    fn walk(
        out: &mut String,
        link: &str,
        prefix: &str,
        children: &BTreeMap<&str, Vec<&JointInfo>>,
        link_mass: &dyn Fn(&str) -> String,
        depth: usize,
    ) {
        let Some(js) = children.get(link) else {
            return;
        };
        if depth > 1000 {
            return; // a cycle: urdf-rs does not check; the chain builder reports it
        }
        for (k, j) in js.iter().enumerate() {
            let last = k + 1 == js.len();
            let branch = if last { "└─ " } else { "├─ " };
            let axis = j
                .axis
                .map_or(String::new(), |a| format!(", axis {}", fmt_vec(&a)));
            let _ = writeln!(
                out,
                "  {prefix}{branch}{} [{}{axis}] → {}  {}",
                j.name,
                j.kind,
                j.child,
                link_mass(&j.child)
            );
            let next = format!("{prefix}{}", if last { "   " } else { "│  " });
            walk(out, &j.child, &next, children, link_mass, depth + 1);
        }
    }
    for r in &ins.roots {
        let _ = writeln!(out, "  {r}  {}", link_mass(r));
        walk(&mut out, r, "", &children, &link_mass, 0);
    }
    match &ins.chain {
        Some(c) => chain_section(&mut out, c),
        None => {
            let _ = writeln!(
                out,
                "\nno chain shown: pass --base LINK --tip LINK (roots: {}; leaves: {})",
                ins.roots.join(", "),
                ins.leaves.join(", ")
            );
        }
    }
    out
}

fn chain_section(out: &mut String, c: &ChainInfo) {
    let _ = writeln!(
        out,
        "\nchain {} → {}: {} moving joints, mass of the moving bodies {} kg",
        c.base,
        c.tip,
        c.dof,
        fmt_num(c.moving_mass)
    );
    let _ = writeln!(
        out,
        "  {:<3} {:<16} {:<10} {:<16} {:>9} {:>9} {:>9} {:>9}",
        "#", "joint", "type", "axis", "lower", "upper", "effort", "velocity"
    );
    for (i, j) in c.joints.iter().enumerate() {
        let _ = writeln!(
            out,
            "  {:<3} {:<16} {:<10} {:<16} {:>9} {:>9} {:>9} {:>9}",
            i,
            j.name,
            j.kind,
            j.axis.map_or("-".into(), |a| fmt_vec(&a)),
            opt(j.lower),
            opt(j.upper),
            opt(j.effort),
            opt(j.velocity)
        );
    }
    let _ = writeln!(
        out,
        "  units: rad, N·m, rad/s for revolute joints; m, N, m/s for prismatic; '-' = not given"
    );
    out.push_str("\nbodies (child link of each joint, off-chain links lumped in; centre of mass in the link frame):\n");
    for (i, b) in c.bodies.iter().enumerate() {
        let _ = writeln!(
            out,
            "  {:<3} {:<16} {:>9} kg  com {}",
            i,
            b.link,
            fmt_num(b.mass),
            fmt_vec(&b.com)
        );
    }
    let _ = writeln!(
        out,
        "  tip `{}` sits at {} in the last joint's frame",
        c.tip,
        fmt_vec(&c.tip_offset)
    );
}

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

use crate::error::CliError;
use crate::output::print;

/// Arguments of `coop inspect`.
#[derive(Debug, Args)]
#[command(after_help = "\
Without --base/--tip the chain runs from the root link to the only leaf, when the tree has one leaf;
otherwise only the tree is shown, with the leaves to choose from.

Examples:
  coop inspect robots/two_link.urdf
  coop inspect robots/panda.urdf --base panda_link0 --tip panda_hand")]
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
}

/// What can go wrong in `coop inspect`.
#[derive(Debug, thiserror::Error)]
pub enum InspectError {
    /// The URDF could not be read or parsed.
    #[error("cannot read the URDF `{}`: {message}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// urdf-rs's message.
        message: String,
    },
    /// A link named on the command line is not in the URDF.
    #[error("{option} {link}: no link of that name in `{}` (links: {available})", path.display())]
    UnknownLink {
        /// `--base` or `--tip`.
        option: &'static str,
        /// The name given.
        link: String,
        /// The file.
        path: PathBuf,
        /// The links it has.
        available: String,
    },
    /// The chain could not be built, or printing failed.
    #[error(transparent)]
    Cli(#[from] CliError),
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

fn joint_type(t: &urdf_rs::JointType) -> &'static str {
    match t {
        urdf_rs::JointType::Revolute => "revolute",
        urdf_rs::JointType::Continuous => "continuous",
        urdf_rs::JointType::Prismatic => "prismatic",
        urdf_rs::JointType::Fixed => "fixed",
        urdf_rs::JointType::Floating => "floating",
        urdf_rs::JointType::Planar => "planar",
        urdf_rs::JointType::Spherical => "spherical",
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or("-".into(), fmt_num)
}

/// Runs `coop inspect`.
pub fn run(args: &InspectArgs) -> Result<(), InspectError> {
    let path = &args.urdf;
    let robot = urdf_rs::read_file(path).map_err(|e| InspectError::Read {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let mut out = String::new();
    let mass: BTreeMap<&str, f64> = robot
        .links
        .iter()
        .map(|l| (l.name.as_str(), l.inertial.mass.value))
        .collect();
    let total: f64 = mass.values().sum();
    let moving = robot
        .joints
        .iter()
        .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
        .count();
    let _ = writeln!(
        out,
        "robot `{}` ({}): {} links, {} joints ({} not fixed), total mass {} kg",
        robot.name,
        path.display(),
        robot.links.len(),
        robot.joints.len(),
        moving,
        fmt_num(total)
    );
    // Tree: children by parent link.
    let mut children: BTreeMap<&str, Vec<&urdf_rs::Joint>> = BTreeMap::new();
    for j in &robot.joints {
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    let is_child = |l: &str| robot.joints.iter().any(|j| j.child.link == l);
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !is_child(l))
        .collect();
    let leaves: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !children.contains_key(l))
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
        children: &BTreeMap<&str, Vec<&urdf_rs::Joint>>,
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
            let kind = joint_type(&j.joint_type);
            let axis = if matches!(j.joint_type, urdf_rs::JointType::Fixed) {
                String::new()
            } else {
                format!(", axis {}", fmt_vec(&j.axis.xyz.0))
            };
            let _ = writeln!(
                out,
                "  {prefix}{branch}{} [{kind}{axis}] → {}  {}",
                j.name,
                j.child.link,
                link_mass(&j.child.link)
            );
            let next = format!("{prefix}{}", if last { "   " } else { "│  " });
            walk(out, &j.child.link, &next, children, link_mass, depth + 1);
        }
    }
    for r in &roots {
        let _ = writeln!(out, "  {r}  {}", link_mass(r));
        walk(&mut out, r, "", &children, &link_mass, 0);
    }
    let link_names = || {
        robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (option, l) in [("--base", &args.base), ("--tip", &args.tip)] {
        if let Some(l) = l {
            if !mass.contains_key(l.as_str()) {
                return Err(InspectError::UnknownLink {
                    option,
                    link: l.clone(),
                    path: path.clone(),
                    available: link_names(),
                });
            }
        }
    }
    let base = args
        .base
        .clone()
        .or_else(|| (roots.len() == 1).then(|| roots[0].to_string()));
    let tip = args
        .tip
        .clone()
        .or_else(|| (leaves.len() == 1).then(|| leaves[0].to_string()));
    let (Some(base), Some(tip)) = (base, tip) else {
        let _ = writeln!(
            out,
            "\nno chain shown: pass --base LINK --tip LINK (roots: {}; leaves: {})",
            roots.join(", "),
            leaves.join(", ")
        );
        print(&out)?;
        return Ok(());
    };
    let chain = Chain::from_urdf_file(path, &base, &tip).map_err(CliError::from)?;
    chain_section(&mut out, &chain, &robot);
    print(&out)?;
    Ok(())
}

fn chain_section(out: &mut String, chain: &Chain, robot: &urdf_rs::Robot) {
    let _ = writeln!(
        out,
        "\nchain {} → {}: {} moving joints, mass of the moving bodies {} kg",
        chain.base_link(),
        chain.tip_link(),
        chain.dof(),
        fmt_num(chain.total_mass())
    );
    let _ = writeln!(
        out,
        "  {:<3} {:<16} {:<10} {:<16} {:>9} {:>9} {:>9} {:>9}",
        "#", "joint", "type", "axis", "lower", "upper", "effort", "velocity"
    );
    for (i, name) in chain.joint_names().iter().enumerate() {
        let urdf = robot.joints.iter().find(|j| &j.name == name);
        let kind = match urdf {
            Some(j) => joint_type(&j.joint_type),
            None => match chain.joint_kinds()[i] {
                JointKind::Revolute => "revolute",
                JointKind::Prismatic => "prismatic",
            },
        };
        let axis = urdf.map_or("-".into(), |j| fmt_vec(&j.axis.xyz.0));
        let l = chain.joint_limits()[i];
        let _ = writeln!(
            out,
            "  {:<3} {:<16} {:<10} {:<16} {:>9} {:>9} {:>9} {:>9}",
            i,
            name,
            kind,
            axis,
            opt(l.lower),
            opt(l.upper),
            opt(l.effort),
            opt(l.velocity)
        );
    }
    let _ = writeln!(
        out,
        "  units: rad, N·m, rad/s for revolute joints; m, N, m/s for prismatic; '-' = not given"
    );
    out.push_str("\nbodies (child link of each joint, off-chain links lumped in; centre of mass in the link frame):\n");
    for (i, link) in chain.body_link_names().iter().enumerate() {
        if let Some(b) = chain.body_inertia(i) {
            let com = b.com();
            let _ = writeln!(
                out,
                "  {:<3} {:<16} {:>9} kg  com {}",
                i,
                link,
                fmt_num(b.mass),
                fmt_vec(&[com.x, com.y, com.z])
            );
        }
    }
    let tip = chain.tip_offset();
    let t = tip.translation.vector;
    let _ = writeln!(
        out,
        "  tip `{}` sits at {} in the last joint's frame",
        chain.tip_link(),
        fmt_vec(&[t.x, t.y, t.z])
    );
}

use nalgebra::Vector3;

use crate::args::check_args;
use crate::forward_kinematics::write_poses;
use crate::passes::base_poses;
use crate::spatial::Motion;
use crate::{Chain, JointKind, Result, Workspace};

/// Tip Jacobian (LOCAL_WORLD_ALIGNED, linear rows first); also runs forward kinematics.
///
/// Column i maps q̇_i to the tip origin's linear velocity (rows 0–2) and the tip's angular
/// velocity (rows 3–5), both in world axes.
pub fn jacobian(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q)])?;
    base_poses(chain, &mut ws.bodies, q);
    write_poses(chain, ws);
    fill_jacobian(chain, ws);
    Ok(())
}

/// J from the base-kinematics pass's body poses: column i is (a_i × (p_tip − p_i), a_i) for a
/// revolute joint and (a_i, 0) for a prismatic one, a_i the joint axis.
pub(crate) fn fill_jacobian(chain: &Chain, ws: &mut Workspace) {
    let b = &ws.bodies;
    let rb = &chain.base_rot;
    for (i, body) in chain.bodies.iter().enumerate() {
        let a: Vector3<f64> = b.rot[i].column(2).into_owned();
        let (lin, ang) = match body.kind {
            JointKind::Revolute => (a.cross(&(b.tip_pos - b.pos[i])), a),
            JointKind::Prismatic => (a, Vector3::zeros()),
        };
        let (lin, ang) = (rb * lin, rb * ang);
        write_column(&mut ws.jacobian, i, &lin, &ang);
    }
}

/// J̇ (into `ws.jacobian_dot`) and J̇q̇ (into `ws.jdot_qdot`); also fills `ws.jacobian` and the poses.
///
/// J̇ is the time derivative of the LOCAL_WORLD_ALIGNED tip Jacobian along q̇; J̇q̇ is the tip's
/// classical acceleration (linear, angular; world axes) at q̈ = 0.
pub fn jacobian_dot(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q), ("qd", qd)])?;
    base_poses(chain, &mut ws.bodies, q);
    write_poses(chain, ws);
    fill_jacobian(chain, ws);
    fill_jacobian_dot(chain, ws, qd);
    Ok(())
}

/// J̇ and J̇q̇ into `ws` from the base-kinematics pass's body poses, through every body's angular
/// and origin velocity (`origin_velocity`): with ȧ_i = ω_i × a_i, column i of J̇ is
/// (ȧ_i × (p_tip − p_i) + a_i × (ṗ_tip − ṗ_i), ȧ_i) for a revolute joint, (ȧ_i, 0) for a
/// prismatic one.
pub(crate) fn fill_jacobian_dot(chain: &Chain, ws: &mut Workspace, qd: &[f64]) {
    let n = chain.dof();
    let b = &mut ws.bodies;
    let mut w = Vector3::zeros();
    let mut pd = Vector3::zeros();
    let mut p_prev = Vector3::zeros();
    for (i, body) in chain.bodies.iter().enumerate() {
        let a: Vector3<f64> = b.rot[i].column(2).into_owned();
        let p = b.pos[i];
        pd += w.cross(&(p - p_prev));
        match body.kind {
            JointKind::Revolute => w += a * qd[i],
            JointKind::Prismatic => pd += a * qd[i],
        }
        b.origin_velocity[i] = Motion { ang: w, lin: pd };
        p_prev = p;
    }
    let tip_pd = if n > 0 {
        let last = &b.origin_velocity[n - 1];
        last.lin + last.ang.cross(&(b.tip_pos - b.pos[n - 1]))
    } else {
        Vector3::zeros()
    };

    let rb = &chain.base_rot;
    let mut acc_lin = Vector3::zeros();
    let mut acc_ang = Vector3::zeros();
    for (i, body) in chain.bodies.iter().enumerate() {
        let a: Vector3<f64> = b.rot[i].column(2).into_owned();
        let vi = &b.origin_velocity[i];
        let a_dot = vi.ang.cross(&a);
        let (lin, ang) = match body.kind {
            JointKind::Revolute => (
                a_dot.cross(&(b.tip_pos - b.pos[i])) + a.cross(&(tip_pd - vi.lin)),
                a_dot,
            ),
            JointKind::Prismatic => (a_dot, Vector3::zeros()),
        };
        acc_lin += lin * qd[i];
        acc_ang += ang * qd[i];
        let (lin, ang) = (rb * lin, rb * ang);
        write_column(&mut ws.jacobian_dot, i, &lin, &ang);
    }
    let (acc_lin, acc_ang) = (rb * acc_lin, rb * acc_ang);
    ws.jdot_qdot = nalgebra::Vector6::new(
        acc_lin.x, acc_lin.y, acc_lin.z, acc_ang.x, acc_ang.y, acc_ang.z,
    );
}

/// J, J̇ and J̇q̇ into `ws` from the spatial axes S_i (`axis`), their rates Ṡ_i = v_i × S_i
/// (`axis_rate`) and the last body's velocity (`velocity`), as the velocity pass leaves them
/// (base frame, linear parts at the base origin). The tip Jacobian's column is
/// J_i = (s_l + s_a × p_tip, s_a), so J̇_i = (ṡ_l + ṡ_a × p_tip + s_a × ṗ_tip, ṡ_a) with
/// ṗ_tip = v_n + ω_n × p_tip.
pub(crate) fn fill_jacobians_from_axes(chain: &Chain, ws: &mut Workspace, qd: &[f64]) {
    // Base-frame vectors to world axes; skipped for an unrotated base (a common placement).
    if chain.base_rot_is_identity {
        jacobians_from_axes(chain, ws, qd, |v| v)
    } else {
        let rb = chain.base_rot;
        jacobians_from_axes(chain, ws, qd, |v| rb * v)
    }
}

/// Writes a motion's linear then angular parts into a 6-element column of J or J̇. A macro, not an
/// `#[inline(always)]` function: the function changed how `arm_terms` was optimised as a whole
/// (+1.5 % instructions per call, callgrind on coop-system's cpu_time bench), the macro compiles
/// to the same machine code as the two blocks written out.
macro_rules! put_motion {
    ($out:ident, $lin:ident, $ang:ident) => {
        $out[0] = $lin.x;
        $out[1] = $lin.y;
        $out[2] = $lin.z;
        $out[3] = $ang.x;
        $out[4] = $ang.y;
        $out[5] = $ang.z;
    };
}

#[inline(always)]
fn jacobians_from_axes(
    chain: &Chain,
    ws: &mut Workspace,
    qd: &[f64],
    to_world: impl Fn(Vector3<f64>) -> Vector3<f64>,
) {
    let b = &ws.bodies;
    let n = chain.dof();
    let tip_v = b.velocity[..n].last().copied().unwrap_or(Motion::zero());
    let p = b.tip_pos;
    let pd = tip_v.lin + tip_v.ang.cross(&p);
    let mut acc_lin = Vector3::zeros();
    let mut acc_ang = Vector3::zeros();
    let jcols = ws.jacobian.as_mut_slice().chunks_exact_mut(6);
    let cols = ws.jacobian_dot.as_mut_slice().chunks_exact_mut(6);
    let axes = b.axis[..n].iter().zip(&b.axis_rate[..n]).zip(qd);
    for ((col, jcol), ((s, sd), &qdi)) in cols.zip(jcols).zip(axes) {
        let jl = to_world(s.lin + s.ang.cross(&p));
        let ja = to_world(s.ang);
        put_motion!(jcol, jl, ja);
        let lin = sd.lin + sd.ang.cross(&p) + s.ang.cross(&pd);
        let ang = sd.ang;
        acc_lin += lin * qdi;
        acc_ang += ang * qdi;
        let (lin, ang) = (to_world(lin), to_world(ang));
        put_motion!(col, lin, ang);
    }
    let (acc_lin, acc_ang) = (to_world(acc_lin), to_world(acc_ang));
    ws.jdot_qdot = nalgebra::Vector6::new(
        acc_lin.x, acc_lin.y, acc_lin.z, acc_ang.x, acc_ang.y, acc_ang.z,
    );
}

/// Column `i` of a 6-row matrix (J or J̇) from its linear and angular parts, linear rows first
/// (LOCAL_WORLD_ALIGNED layout).
#[inline(always)]
fn write_column(m: &mut nalgebra::DMatrix<f64>, i: usize, lin: &Vector3<f64>, ang: &Vector3<f64>) {
    let mut col = m.column_mut(i);
    col.fixed_rows_mut::<3>(0).copy_from(lin);
    col.fixed_rows_mut::<3>(3).copy_from(ang);
}

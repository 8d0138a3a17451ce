use crate::args::check_args;
use crate::coriolis_matrix::fill_coriolis;
use crate::forward_kinematics::write_tip_pose;
use crate::jacobian::fill_jacobians_from_axes;
use crate::passes::{base_axes_and_inertias, tip_frame};
use crate::{Chain, Result, Workspace};

/// Every term of the joint-space model (eq. 8) and of the tip kinematics at (q, q̇) in one pass:
/// the forward kinematics runs once instead of once per algorithm.
///
/// Fills what [`jacobian_dot`](crate::jacobian_dot), [`crba`](crate::crba),
/// [`gravity`](crate::gravity) and [`coriolis_matrix`](crate::coriolis_matrix) fill, with the same
/// values (to rounding): `ws.tip_pose`, `ws.jacobian`, `ws.jacobian_dot`,
/// `ws.jdot_qdot`, `ws.mass_matrix` (M_r), `ws.coriolis` (C_r, Ṁ − 2C skew-symmetric) and
/// `ws.gravity_torque` (g_r). The shared base-kinematics, velocity and composite-inertia passes
/// feed the Coriolis matrix, the CRBA's M and G alike; J and J̇ come from the spatial axes and
/// their rates. `ws.body_poses` is left untouched: the per-body poses cost a
/// rotation-to-quaternion conversion each and the task-space models need only the tip; call
/// [`forward_kinematics`](crate::forward_kinematics) for them. Allocation-free.
pub fn arm_terms(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q), ("qd", qd)])?;
    let last = base_axes_and_inertias(chain, &mut ws.bodies, q);
    tip_frame(chain, &mut ws.bodies, &last);
    write_tip_pose(chain, ws);
    fill_coriolis(
        chain,
        &mut ws.bodies,
        &mut ws.coriolis,
        qd,
        Some((&mut ws.mass_matrix, &mut ws.gravity_torque)),
    );
    fill_jacobians_from_axes(chain, ws, qd);
    Ok(())
}

use crate::args::check_args;
use crate::forward_kinematics::write_tip_pose;
use crate::jacobian::fill_jacobians_from_axes;
use crate::passes::{
    base_axes_and_inertias, base_velocities, composite_inertias, mass_matrix_column, tip_frame,
};
use crate::spatial::{Force, Motion};
use crate::{Chain, Result, Workspace};

/// What a forward-dynamics plant needs from one arm at (q, q̇), in one kinematics pass: the tip
/// kinematics (`ws.tip_pose`, `ws.jacobian`, `ws.jacobian_dot`, `ws.jdot_qdot`),
/// M_r(q) (`ws.mass_matrix`) and the nonlinear effects h = C_r(q, q̇) q̇ + G_r(q) of eq. (8)
/// (`ws.nonlinear`), with the same values (to rounding) as [`jacobian_dot`](crate::jacobian_dot),
/// [`crba`](crate::crba) and [`nonlinear_effects`](crate::nonlinear_effects).
///
/// The shared base-kinematics, velocity and composite-inertia passes (CRBA for M), with h from a
/// base-frame Newton–Euler pass (RNEA at q̈ = 0) folded into them: outboard, each body's force
/// f_i = I_i a_i + v_i ×* I_i v_i with a_i = Σ_{k ≤ i} Ṡ_k q̇_k and the base accelerating at −g;
/// inboard, h_j = S_jᵀ Σ_{i ≥ j} f_i. Leaner than [`arm_terms`](crate::arm_terms), which forms
/// the Coriolis matrix. Leaves `ws.coriolis`, `ws.gravity_torque` and `ws.body_poses` untouched
/// (the per-body poses cost a rotation-to-quaternion conversion each; call
/// [`forward_kinematics`](crate::forward_kinematics) for them). Allocation-free.
pub fn plant_terms(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q), ("qd", qd)])?;
    let b = &mut ws.bodies;
    let last = base_axes_and_inertias(chain, b, q);
    tip_frame(chain, b, &last);
    let mut acc = Motion {
        ang: nalgebra::Vector3::zeros(),
        lin: -chain.gravity_base,
    };
    base_velocities(b, qd, |i, qdi, v, sd, b| {
        acc.ang += sd.ang * qdi;
        acc.lin += sd.lin * qdi;
        let ine = &b.inertia[i];
        let fv = ine.times(v);
        let fa = ine.times(&acc);
        b.force[i] = Force {
            ang: fa.ang + v.ang.cross(&fv.ang) + v.lin.cross(&fv.lin),
            lin: fa.lin + v.ang.cross(&fv.lin),
        };
    });
    let mut fc = Force::zero();
    let m = ws.mass_matrix.as_mut_slice();
    let h = &mut ws.nonlinear;
    composite_inertias(b, |i, ic, b| {
        fc.ang += b.force[i].ang;
        fc.lin += b.force[i].lin;
        h[i] = b.axis[i].dot(&fc);
        let f = ic.times(&b.axis[i]);
        mass_matrix_column(&b.axis, i, &f, m);
    });
    write_tip_pose(chain, ws);
    fill_jacobians_from_axes(chain, ws, qd);
    Ok(())
}

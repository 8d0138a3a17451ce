use nalgebra::Vector3;

use crate::crba::{base_inertias, inertia_times, spatial_axes};
use crate::forward_kinematics::{base_kinematics, write_tip_pose};
use crate::jacobian::fill_jacobians_from_axes;
use crate::spatial::{check_input, check_workspace};
use crate::{Chain, DynamicsError, Workspace};

/// What a forward-dynamics plant needs from one arm at (q, q̇), in one kinematics pass: the tip
/// kinematics (`ws.tip_pose`, `ws.jacobian`, `ws.jacobian_dot`, `ws.jdot_qdot`),
/// M_r(q) (`ws.mass_matrix`) and the nonlinear effects h = C_r(q, q̇) q̇ + G_r(q) of eq. (8)
/// (`ws.nonlinear`), with the same values (to rounding) as [`jacobian_dot`](crate::jacobian_dot),
/// [`crba`](crate::crba) and [`nonlinear_effects`](crate::nonlinear_effects).
///
/// Leaner than [`arm_terms`](crate::arm_terms): h comes from a base-frame Newton–Euler pass
/// (f_i = I_i a_i + v_i ×* I_i v_i with the base accelerating at −g, τ_j = S_jᵀ Σ_{i≥j} f_i) instead
/// of the Coriolis matrix. Leaves `ws.coriolis`, `ws.gravity_torque` and `ws.body_poses` untouched
/// (the per-body poses cost a rotation-to-quaternion conversion each; call
/// [`forward_kinematics`](crate::forward_kinematics) for them). Allocation-free.
pub fn plant_terms(
    chain: &Chain,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
) -> Result<(), DynamicsError> {
    check_workspace(chain, ws)?;
    let n = chain.dof();
    check_input("q", q, n)?;
    check_input("qd", qd, n)?;
    base_kinematics(chain, &mut ws.scratch, q);
    write_tip_pose(chain, ws);
    let s = &mut ws.scratch;
    base_inertias(chain, s);
    spatial_axes(chain, s);
    // Outboard: velocities, Ṡ (v3, v4), velocity-product accelerations with the base at −g, and
    // each body's force (angular → v6, linear → pos, which nothing reads after `write_tip_pose`).
    let mut w = Vector3::zeros();
    let mut v = Vector3::zeros();
    let mut aa = Vector3::zeros();
    let mut al = -chain.gravity_base;
    for (i, &qdi) in qd.iter().enumerate() {
        w += s.v1[i] * qdi;
        v += s.v2[i] * qdi;
        let sda = w.cross(&s.v1[i]);
        let sdl = w.cross(&s.v2[i]) + v.cross(&s.v1[i]);
        s.v3[i] = sda;
        s.v4[i] = sdl;
        aa += sda * qdi;
        al += sdl * qdi;
        let (m, h, ib) = (s.s1[i], s.v5[i], s.m1[i]);
        let (nv, fv) = inertia_times(m, &h, &ib, &w, &v);
        let (na, fa) = inertia_times(m, &h, &ib, &aa, &al);
        s.v6[i] = na + w.cross(&nv) + v.cross(&fv);
        s.pos[i] = fa + w.cross(&fv);
    }
    // Inboard: composite inertias and forces; M column i and h_i.
    let mut mc = 0.0;
    let mut hc = Vector3::zeros();
    let mut ic = nalgebra::Matrix3::zeros();
    let mut fn_c = Vector3::zeros();
    let mut ff_c = Vector3::zeros();
    let ms = ws.mass_matrix.as_mut_slice();
    for i in (0..n).rev() {
        mc += s.s1[i];
        hc += s.v5[i];
        ic += s.m1[i];
        fn_c += s.v6[i];
        ff_c += s.pos[i];
        ws.nonlinear[i] = s.v1[i].dot(&fn_c) + s.v2[i].dot(&ff_c);
        let (f2n, f2f) = inertia_times(mc, &hc, &ic, &s.v1[i], &s.v2[i]);
        for j in 0..=i {
            let mji = s.v1[j].dot(&f2n) + s.v2[j].dot(&f2f);
            ms[j + i * n] = mji;
            ms[i + j * n] = mji;
        }
    }
    fill_jacobians_from_axes(chain, ws, qd);
    Ok(())
}

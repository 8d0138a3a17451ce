use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::crba::{base_inertias, inertia_times, spatial_axes};
use crate::forward_kinematics::base_kinematics;
use crate::spatial::{check_input, check_workspace, skew};
use crate::workspace::Scratch;
use crate::{Chain, DynamicsError, Workspace};

/// Coriolis matrix C(q, q̇) into `ws.coriolis`, Christoffel-consistent: Ṁ − 2C is skew-symmetric
/// (the paper's C_r in eq. 8 and its Property 2).
///
/// C = Σ_i J_iᵀ (I_i J̇_i + B_i J_i) with the body Coriolis matrix
/// B_i = ½[(v_i×*) I_i − I_i (v_i×) + (I_i v_i)×̄] (Echeandia & Wensing 2021; the same
/// factorisation as Pinocchio's `computeCoriolisMatrix`). In the base frame the sums over outboard
/// bodies are plain sums, and for a chain
/// C_ji = S_jᵀ(I_c,i Ṡ_i + B_c,i S_i) (j ≤ i), C_ij = Ṡ_jᵀ I_c,i S_i + S_jᵀ B_c,iᵀ S_i (j < i),
/// with Ṡ_i = v_i × S_i. B has only two non-zero 3×3 blocks (its columns for the linear part of
/// the motion vanish), which this code exploits.
pub fn coriolis_matrix(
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
    fill_coriolis(chain, &mut ws.scratch, &mut ws.coriolis, qd, None);
    Ok(())
}

/// C(q, q̇) into `c` from the scratch's base-frame poses (after `base_kinematics`); with `extra`,
/// also M(q) (full symmetric, as `crba`) and G(q) (as `gravity`) from the same composite inertias:
/// M_ji = S_jᵀ I_c,i S_i, G_i = S_iᵀ I_c,i (0, −g). Overwrites the scratch's per-body vectors.
#[inline]
pub(crate) fn fill_coriolis(
    chain: &Chain,
    s: &mut Scratch,
    c: &mut DMatrix<f64>,
    qd: &[f64],
    mut extra: Option<(&mut DMatrix<f64>, &mut DVector<f64>)>,
) {
    let n = chain.dof();
    base_inertias(chain, s);
    spatial_axes(chain, s);
    // Body velocities (base frame, linear part at the base origin), Ṡ (v3, v4) and the blocks of B:
    // B11 → m2, B21 = [b21×] with b21 → v6.
    let mut w = Vector3::zeros();
    let mut v = Vector3::zeros();
    for (i, &qdi) in qd.iter().enumerate() {
        w += s.v1[i] * qdi;
        v += s.v2[i] * qdi;
        s.v3[i] = w.cross(&s.v1[i]);
        s.v4[i] = w.cross(&s.v2[i]) + v.cross(&s.v1[i]);
        let m = s.s1[i];
        let h = s.v5[i];
        let ib = s.m1[i];
        let nv = ib * w + h.cross(&v);
        let vh = v.dot(&h);
        // [w×] Ī − Ī [w×] = P + Pᵀ with P = [w×] Ī (Ī symmetric, [w×] skew), column by column
        // as cross products (no multiplications by the zeros of [w×]).
        let p = Matrix3::from_columns(&[
            w.cross(&ib.column(0).into_owned()),
            w.cross(&ib.column(1).into_owned()),
            w.cross(&ib.column(2).into_owned()),
        ]);
        let hv = h * v.transpose();
        let mut b11: Matrix3<f64> = p + p.transpose() - (hv + hv.transpose()) - skew(&nv);
        b11[(0, 0)] += 2.0 * vh;
        b11[(1, 1)] += 2.0 * vh;
        b11[(2, 2)] += 2.0 * vh;
        s.m2[i] = b11 * 0.5;
        s.v6[i] = -(w.cross(&h) + v * m);
    }
    // Composite sums (outboard).
    for i in (1..n).rev() {
        s.s1[i - 1] += s.s1[i];
        s.v5[i - 1] = s.v5[i - 1] + s.v5[i];
        s.m1[i - 1] = s.m1[i - 1] + s.m1[i];
        s.m2[i - 1] = s.m2[i - 1] + s.m2[i];
        s.v6[i - 1] = s.v6[i - 1] + s.v6[i];
    }
    let neg_g = -chain.gravity_base;
    for i in 0..n {
        let (m, h, ib, bc11, bc21) = (s.s1[i], s.v5[i], s.m1[i], s.m2[i], s.v6[i]);
        let (sa, sl, sda, sdl) = (s.v1[i], s.v2[i], s.v3[i], s.v4[i]);
        // F1 = Ic Ṡ_i + Bc S_i
        let (mut f1n, mut f1f) = inertia_times(m, &h, &ib, &sda, &sdl);
        f1n += bc11 * sa;
        f1f += bc21.cross(&sa);
        // F2 = Ic S_i
        let (f2n, f2f) = inertia_times(m, &h, &ib, &sa, &sl);
        // F3 = Bcᵀ S_i (angular part only): B11ᵀ s_ang + [b21×]ᵀ s_lin
        let f3n = bc11.tr_mul(&sa) - bc21.cross(&sl);
        // Column-major: entry (r, k) at r + k n.
        let cs = c.as_mut_slice();
        let axes = s.v1[..i].iter().zip(&s.v2[..i]);
        for (j, ((a1, a2), (d1, d2))) in axes.zip(s.v3[..i].iter().zip(&s.v4[..i])).enumerate() {
            cs[j + i * n] = a1.dot(&f1n) + a2.dot(&f1f);
            cs[i + j * n] = d1.dot(&f2n) + d2.dot(&f2f) + a1.dot(&f3n);
        }
        cs[i + i * n] = sa.dot(&f1n) + sl.dot(&f1f);
        if let Some((mm, g)) = extra.as_mut() {
            let ms = mm.as_mut_slice();
            for (j, (a1, a2)) in s.v1[..=i].iter().zip(&s.v2[..=i]).enumerate() {
                let mji = a1.dot(&f2n) + a2.dot(&f2f);
                ms[j + i * n] = mji;
                ms[i + j * n] = mji;
            }
            // I_c (0, −g) = (h × (−g), −m g)
            g[i] = sa.dot(&h.cross(&neg_g)) + sl.dot(&(neg_g * m));
        }
    }
}

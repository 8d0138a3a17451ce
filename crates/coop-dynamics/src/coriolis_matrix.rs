use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::args::check_args;
use crate::passes::{
    base_axes_and_inertias, base_velocities, composite_inertias, mass_matrix_column,
};
use crate::spatial::{skew, Motion};
use crate::workspace::{BodyData, CoriolisBlocks};
use crate::{Chain, Result, SpatialInertia, Workspace};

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
pub fn coriolis_matrix(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q), ("qd", qd)])?;
    base_axes_and_inertias(chain, &mut ws.bodies, q);
    fill_coriolis(chain, &mut ws.bodies, &mut ws.coriolis, qd, None);
    Ok(())
}

/// B_i's blocks for a body with inertia `ine` moving at `v` (base frame):
/// B₁₁ = ½([ω×]Ī − Ī[ω×] − (h vᵀ + v hᵀ − 2(v·h)1) − [(Īω + h × v)×]), b₂₁ = −(ω × h + m v).
#[inline(always)]
fn body_coriolis(ine: &SpatialInertia, v: &Motion) -> CoriolisBlocks {
    let (w, v, m, h, ib) = (v.ang, v.lin, ine.mass, ine.first_moment, ine.rotational);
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
    CoriolisBlocks {
        b11: b11 * 0.5,
        b21: -(w.cross(&h) + v * m),
    }
}

/// C(q, q̇) into `c` after the base-kinematics pass (`base_axes_and_inertias`): the velocity pass
/// with each body's B_i (`coriolis`), then the composite-inertia pass with the composite B_c,i
/// summed alongside and the columns of C formed from both. With `extra`, also M(q) (full
/// symmetric, as `crba`) and G(q) (as `gravity`) from the same composite inertias:
/// M_ji = S_jᵀ I_c,i S_i, G_i = S_iᵀ I_c,i (0, −g).
#[inline]
pub(crate) fn fill_coriolis(
    chain: &Chain,
    b: &mut BodyData,
    c: &mut DMatrix<f64>,
    qd: &[f64],
    mut extra: Option<(&mut DMatrix<f64>, &mut DVector<f64>)>,
) {
    let n = chain.dof();
    base_velocities(b, qd, |i, _, v, _, b| {
        b.coriolis[i] = body_coriolis(&b.inertia[i], v);
    });
    let neg_g = -chain.gravity_base;
    let cs = c.as_mut_slice();
    let mut bc11 = Matrix3::zeros();
    let mut bc21 = Vector3::zeros();
    composite_inertias(b, |i, ic, b| {
        bc11 += b.coriolis[i].b11;
        bc21 += b.coriolis[i].b21;
        let (s, sd) = (b.axis[i], b.axis_rate[i]);
        // F1 = Ic Ṡ_i + Bc S_i
        let mut f1 = ic.times(&sd);
        f1.ang += bc11 * s.ang;
        f1.lin += bc21.cross(&s.ang);
        // F2 = Ic S_i
        let f2 = ic.times(&s);
        // F3 = Bcᵀ S_i (angular part only): B11ᵀ s_ang + [b21×]ᵀ s_lin
        let f3n = bc11.tr_mul(&s.ang) - bc21.cross(&s.lin);
        // Column-major: entry (r, k) at r + k n.
        for (j, (sj, sdj)) in b.axis[..i].iter().zip(&b.axis_rate[..i]).enumerate() {
            cs[j + i * n] = sj.dot(&f1);
            cs[i + j * n] = sdj.dot(&f2) + sj.ang.dot(&f3n);
        }
        cs[i + i * n] = s.dot(&f1);
        if let Some((mm, g)) = extra.as_mut() {
            mass_matrix_column(&b.axis, i, &f2, mm.as_mut_slice());
            // I_c (0, −g) = (h × (−g), −m g)
            g[i] = s.ang.dot(&ic.first_moment.cross(&neg_g)) + s.lin.dot(&(neg_g * ic.mass));
        }
    });
}

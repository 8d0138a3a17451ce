use nalgebra::{Matrix3, Vector3};

use crate::chain::InertiaFactors;
use crate::spatial::{check_input, check_workspace};
use crate::workspace::Scratch;
use crate::{Chain, DynamicsError, JointKind, Workspace};

/// Composite rigid-body algorithm: full symmetric M(q) into `ws.mass_matrix` (the paper's M_r in eq. 8).
///
/// Works in the base frame: composite inertias about the base origin are plain sums, and
/// M_ji = S_jᵀ I_c,i S_i for j ≤ i, with S the joints' spatial axes.
pub fn crba(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> Result<(), DynamicsError> {
    check_workspace(chain, ws)?;
    let n = chain.dof();
    check_input("q", q, n)?;
    let s = &mut ws.scratch;
    // Outboard: base-frame poses, spatial axes (v1, v2) and body inertias (s1, v5, m1), one pass.
    // The bodies' inertias are independent of each other, so this pass has plenty of
    // instruction-level parallelism; only the pose chain is serial.
    let mut r0 = Matrix3::identity();
    let mut p0 = Vector3::zeros();
    for (i, body) in chain.bodies.iter().enumerate() {
        let (r, p) = body.local_transform(q[i]);
        if i == 0 {
            r0 = r;
            p0 = p;
        } else {
            p0 += r0 * p;
            r0 *= r;
        }
        let a: Vector3<f64> = r0.column(2).into_owned();
        let (sa, sl) = match body.kind {
            JointKind::Revolute => (a, p0.cross(&a)),
            JointKind::Prismatic => (Vector3::zeros(), a),
        };
        s.v1[i] = sa;
        s.v2[i] = sl;
        let (m, h0, i0) = inertia_about_base(&r0, &p0, &body.factors);
        s.s1[i] = m;
        s.v5[i] = h0;
        s.m1[i] = i0;
    }
    // Inboard: running composite inertia I_c,i (plain sums in the base frame) and column i of M
    // by independent dot products.
    let mut mc = 0.0;
    let mut hc = Vector3::zeros();
    let mut ic = Matrix3::zeros();
    let m = &mut ws.mass_matrix;
    for i in (0..n).rev() {
        mc += s.s1[i];
        hc += s.v5[i];
        ic += s.m1[i];
        let (fn_, ff) = inertia_times(mc, &hc, &ic, &s.v1[i], &s.v2[i]);
        for j in 0..=i {
            let mji = s.v1[j].dot(&fn_) + s.v2[j].dot(&ff);
            m[(j, i)] = mji;
            m[(i, j)] = mji;
        }
    }
    Ok(())
}

/// A body's inertia moved to the base: mass, first moment and rotational inertia about the base
/// origin in base axes, for a body frame at (`r`, `p`). With the world COM c = p + R c_body,
/// Ī₀ = R I_com Rᵀ + m(|c|² 1 − c cᵀ) = (λ + m|c|²) 1 + a aᵀ + b bᵀ − (√m c)(√m c)ᵀ,
/// a = R w₁, b = R w₂ (see `InertiaFactors`).
#[inline(always)]
pub(crate) fn inertia_about_base(
    r: &Matrix3<f64>,
    p: &Vector3<f64>,
    f: &InertiaFactors,
) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let c = p + r * f.com;
    let a = r * f.w1;
    let b = r * f.w2;
    let sc = c * f.sqrt_mass;
    let d = f.lambda + f.mass * c.dot(&c);
    let e = |i: usize, j: usize| a[i] * a[j] + b[i] * b[j] - sc[i] * sc[j];
    let (xx, xy, xz, yy, yz, zz) = (
        e(0, 0) + d,
        e(0, 1),
        e(0, 2),
        e(1, 1) + d,
        e(1, 2),
        e(2, 2) + d,
    );
    (
        f.mass,
        c * f.mass,
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
    )
}

/// Every body's spatial inertia about the base origin in base axes: mass → `s1`, first moment →
/// `v5`, rotational inertia → `m1`. Needs `base_kinematics` first.
#[inline]
pub(crate) fn base_inertias(chain: &Chain, s: &mut Scratch) {
    for (i, body) in chain.bodies.iter().enumerate() {
        let (m, h0, i0) = inertia_about_base(&s.w_rot[i], &s.w_pos[i], &body.factors);
        s.s1[i] = m;
        s.v5[i] = h0;
        s.m1[i] = i0;
    }
}

/// Spatial axes S_i (angular → `v1`, linear at the base origin → `v2`), base frame.
#[inline]
pub(crate) fn spatial_axes(chain: &Chain, s: &mut Scratch) {
    for (i, body) in chain.bodies.iter().enumerate() {
        let a: Vector3<f64> = s.w_rot[i].column(2).into_owned();
        match body.kind {
            JointKind::Revolute => {
                s.v1[i] = a;
                s.v2[i] = s.w_pos[i].cross(&a);
            }
            JointKind::Prismatic => {
                s.v1[i] = Vector3::zeros();
                s.v2[i] = a;
            }
        }
    }
}

/// Spatial inertia (m, h, Ī) times a motion (ω, v): (Ī ω + h × v, m v − h × ω).
#[inline(always)]
pub(crate) fn inertia_times(
    m: f64,
    h: &Vector3<f64>,
    ib: &Matrix3<f64>,
    w: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    (ib * w + h.cross(v), v * m - h.cross(w))
}

use nalgebra::{Matrix3, Vector3};

use crate::forward_kinematics::base_kinematics;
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
    base_kinematics(chain, s, q);
    base_inertias(chain, s);
    spatial_axes(chain, s);
    // Composite inertias (suffix sums).
    for i in (1..n).rev() {
        s.s1[i - 1] += s.s1[i];
        s.v5[i - 1] = s.v5[i - 1] + s.v5[i];
        s.m1[i - 1] = s.m1[i - 1] + s.m1[i];
    }
    let m = &mut ws.mass_matrix;
    for i in 0..n {
        let (fn_, ff) = inertia_times(s.s1[i], &s.v5[i], &s.m1[i], &s.v1[i], &s.v2[i]);
        for j in 0..=i {
            let mji = s.v1[j].dot(&fn_) + s.v2[j].dot(&ff);
            m[(j, i)] = mji;
            m[(i, j)] = mji;
        }
    }
    Ok(())
}

/// Every body's spatial inertia about the base origin in base axes: mass → `s1`, first moment →
/// `v5`, rotational inertia → `m1`. Needs `base_kinematics` first.
#[inline]
pub(crate) fn base_inertias(chain: &Chain, s: &mut Scratch) {
    for (i, body) in chain.bodies.iter().enumerate() {
        let r = &s.w_rot[i];
        let p = &s.w_pos[i];
        let ine = &body.inertia;
        let m = ine.mass;
        let h = r * ine.first_moment;
        let rot = r * ine.rotational * r.transpose();
        // Parallel axis to the base origin: Ī₀ = R Ī Rᵀ − m[p×]² − [p×][h×] − [h×][p×].
        let ph = p.dot(&h);
        let pp = p.dot(p);
        let mut i0: Matrix3<f64> =
            rot - (h * p.transpose() + p * h.transpose()) - p * p.transpose() * m;
        let d = m * pp + 2.0 * ph;
        i0[(0, 0)] += d;
        i0[(1, 1)] += d;
        i0[(2, 2)] += d;
        s.s1[i] = m;
        s.v5[i] = h + p * m;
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

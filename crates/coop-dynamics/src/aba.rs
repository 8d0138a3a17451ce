use nalgebra::{Matrix3, Vector3};

use crate::spatial::{check_input, check_workspace, cross_ez, skew};
use crate::{Chain, DynamicsError, JointKind, Workspace};

/// Articulated-body forward dynamics q̈ = M⁻¹(τ − C q̇ − G) into `ws.qdd`
/// (the paper's eq. 8 solved for q̈, without the contact term).
///
/// Featherstone's articulated-body algorithm in the bodies' local frames. Articulated inertias
/// are kept as their three 3×3 blocks `[[A, B], [Bᵀ, D]]` and moved to the parent with 3×3
/// products only. Fails with [`DynamicsError::SingularInertia`] when a joint moves no inertia.
pub fn aba(
    chain: &Chain,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<(), DynamicsError> {
    check_workspace(chain, ws)?;
    let n = chain.dof();
    check_input("q", q, n)?;
    check_input("qd", qd, n)?;
    check_input("tau", tau, n)?;
    let s = &mut ws.scratch;
    // Pass 1: velocities, bias accelerations c (v3, v4), rigid inertias (m1, m2, m3) and bias
    // forces pA (v5, v6).
    let mut w_p = Vector3::zeros();
    let mut v_p = Vector3::zeros();
    for (i, body) in chain.bodies.iter().enumerate() {
        let (r, p) = body.local_transform(q[i]);
        let qdi = qd[i];
        let mut w = r.tr_mul(&w_p);
        let mut v = r.tr_mul(&(v_p + w_p.cross(&p)));
        match body.kind {
            JointKind::Revolute => {
                w.z += qdi;
                s.v3[i] = cross_ez(&w) * qdi;
                s.v4[i] = cross_ez(&v) * qdi;
            }
            JointKind::Prismatic => {
                v.z += qdi;
                s.v3[i] = Vector3::zeros();
                s.v4[i] = cross_ez(&w) * qdi;
            }
        }
        let ine = &body.inertia;
        let h = &ine.first_moment;
        let nv = ine.rotational * w + h.cross(&v);
        let fv = v * ine.mass - h.cross(&w);
        s.v5[i] = w.cross(&nv) + v.cross(&fv);
        s.v6[i] = w.cross(&fv);
        s.m1[i] = ine.rotational;
        s.m2[i] = skew(h);
        s.m3[i] = Matrix3::from_diagonal_element(ine.mass);
        s.rot[i] = r;
        s.pos[i] = p;
        w_p = w;
        v_p = v;
    }
    // Pass 2: articulated inertias and bias forces, inboard. U → (v1, v2), D → s1, u → s2.
    for i in (0..n).rev() {
        let (a, b, d) = (s.m1[i], s.m2[i], s.m3[i]);
        let (ua, ul, dd, pz) = match chain.bodies[i].kind {
            JointKind::Revolute => (
                a.column(2).into_owned(),
                b.row(2).transpose(),
                a[(2, 2)],
                s.v5[i].z,
            ),
            JointKind::Prismatic => (
                b.column(2).into_owned(),
                d.column(2).into_owned(),
                d[(2, 2)],
                s.v6[i].z,
            ),
        };
        if !(dd > 0.0 && dd.is_finite()) {
            return Err(DynamicsError::SingularInertia {
                index: i,
                value: dd,
            });
        }
        let u = tau[i] - pz;
        s.v1[i] = ua;
        s.v2[i] = ul;
        s.s1[i] = dd;
        s.s2[i] = u;
        if i == 0 {
            continue;
        }
        let inv = 1.0 / dd;
        // Ia = IA − U Uᵀ / D
        let ia_a = a - ua * ua.transpose() * inv;
        let ia_b = b - ua * ul.transpose() * inv;
        let ia_d = d - ul * ul.transpose() * inv;
        // pa = pA + Ia c + U u / D
        let (c_w, c_v) = (s.v3[i], s.v4[i]);
        let ui = u * inv;
        let pa_n = s.v5[i] + ia_a * c_w + ia_b * c_v + ua * ui;
        let pa_f = s.v6[i] + ia_b.tr_mul(&c_w) + ia_d * c_v + ul * ui;
        // To the parent: rotate the blocks by R, then shift by p.
        let r = s.rot[i];
        let p = s.pos[i];
        let a1 = r * ia_a * r.transpose();
        let b1 = r * ia_b * r.transpose();
        let d1 = r * ia_d * r.transpose();
        let pm = skew(&p);
        let pd1 = pm * d1;
        let pb1t = pm * b1.transpose();
        s.m1[i - 1] += a1 + pb1t + pb1t.transpose() - pd1 * pm;
        s.m2[i - 1] += b1 + pd1;
        s.m3[i - 1] += d1;
        let f_par = r * pa_f;
        s.v5[i - 1] += r * pa_n + p.cross(&f_par);
        s.v6[i - 1] += f_par;
    }
    // Pass 3: accelerations, outboard.
    let mut dw_p = Vector3::zeros();
    let mut a_p = -chain.gravity_base;
    for i in 0..n {
        let r = &s.rot[i];
        let p = &s.pos[i];
        let dw = r.tr_mul(&dw_p) + s.v3[i];
        let a = r.tr_mul(&(a_p + dw_p.cross(p))) + s.v4[i];
        let qddi = (s.s2[i] - s.v1[i].dot(&dw) - s.v2[i].dot(&a)) / s.s1[i];
        ws.qdd[i] = qddi;
        let (mut dw, mut a) = (dw, a);
        match chain.bodies[i].kind {
            JointKind::Revolute => dw.z += qddi,
            JointKind::Prismatic => a.z += qddi,
        }
        dw_p = dw;
        a_p = a;
    }
    Ok(())
}

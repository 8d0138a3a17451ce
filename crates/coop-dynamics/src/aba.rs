use nalgebra::{Matrix3, Vector3};

use crate::args::check_args;
use crate::spatial::{cross_ez, skew, Force, Motion};
use crate::workspace::ArticulatedInertia;
use crate::{Chain, DynamicsError, JointKind, Result, Workspace};

/// Articulated-body forward dynamics q̈ = M⁻¹(τ − C q̇ − G) into `ws.qdd`
/// (the paper's eq. 8 solved for q̈, without the contact term).
///
/// Featherstone's articulated-body algorithm in the bodies' local frames. Articulated inertias
/// are kept as their three 3×3 blocks `[[A, B], [Bᵀ, D]]` and moved to the parent with 3×3
/// products only. Fails with [`DynamicsError::SingularInertia`] when a joint moves no inertia.
pub fn aba(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q), ("qd", qd), ("tau", tau)])?;
    let n = chain.dof();
    // Slices of length n (checked above), so the passes below index them without bounds checks.
    let (bodies, q, qd, tau) = (&chain.bodies[..n], &q[..n], &qd[..n], &tau[..n]);
    let b = &mut ws.bodies;
    // Pass 1: velocities, bias accelerations c, rigid inertias and bias forces pA.
    let mut w_p = Vector3::zeros();
    let mut v_p = Vector3::zeros();
    for (i, body) in bodies.iter().enumerate() {
        let (r, p) = body.local_transform(q[i]);
        let qdi = qd[i];
        let mut w = r.tr_mul(&w_p);
        let mut v = r.tr_mul(&(v_p + w_p.cross(&p)));
        match body.kind {
            JointKind::Revolute => {
                w.z += qdi;
                b.bias_acceleration[i] = Motion {
                    ang: cross_ez(&w) * qdi,
                    lin: cross_ez(&v) * qdi,
                };
            }
            JointKind::Prismatic => {
                v.z += qdi;
                b.bias_acceleration[i] = Motion {
                    ang: Vector3::zeros(),
                    lin: cross_ez(&w) * qdi,
                };
            }
        }
        let ine = &body.inertia;
        let h = &ine.first_moment;
        let nv = ine.rotational * w + h.cross(&v);
        let fv = v * ine.mass - h.cross(&w);
        b.articulated_bias[i] = Force {
            ang: w.cross(&nv) + v.cross(&fv),
            lin: w.cross(&fv),
        };
        b.articulated[i] = ArticulatedInertia {
            a: ine.rotational,
            b: skew(h),
            d: Matrix3::from_diagonal_element(ine.mass),
        };
        b.local_rot[i] = r;
        b.local_pos[i] = p;
        w_p = w;
        v_p = v;
    }
    // Pass 2: articulated inertias and bias forces, inboard; U_i, D_i, u_i.
    let local_rot = &b.local_rot[..n];
    let local_pos = &b.local_pos[..n];
    let bias_acceleration = &b.bias_acceleration[..n];
    let articulated = &mut b.articulated[..n];
    let articulated_bias = &mut b.articulated_bias[..n];
    let (aba_u, aba_d, aba_bias) = (&mut b.aba_u[..n], &mut b.aba_d[..n], &mut b.aba_bias[..n]);
    for i in (0..n).rev() {
        let ArticulatedInertia { a, b: bb, d } = articulated[i];
        let pa = articulated_bias[i];
        let (ua, ul, dd, pz) = match bodies[i].kind {
            JointKind::Revolute => (
                a.column(2).into_owned(),
                bb.row(2).transpose(),
                a[(2, 2)],
                pa.ang.z,
            ),
            JointKind::Prismatic => (
                bb.column(2).into_owned(),
                d.column(2).into_owned(),
                d[(2, 2)],
                pa.lin.z,
            ),
        };
        if !(dd > 0.0 && dd.is_finite()) {
            return Err(DynamicsError::SingularInertia {
                index: i,
                value: dd,
            });
        }
        let u = tau[i] - pz;
        aba_u[i] = Force { ang: ua, lin: ul };
        aba_d[i] = dd;
        aba_bias[i] = u;
        if i == 0 {
            continue;
        }
        let inv = 1.0 / dd;
        // Ia = IA − U Uᵀ / D
        let ia_a = a - ua * ua.transpose() * inv;
        let ia_b = bb - ua * ul.transpose() * inv;
        let ia_d = d - ul * ul.transpose() * inv;
        // pa = pA + Ia c + U u / D
        let Motion { ang: c_w, lin: c_v } = bias_acceleration[i];
        let ui = u * inv;
        let pa_n = pa.ang + ia_a * c_w + ia_b * c_v + ua * ui;
        let pa_f = pa.lin + ia_b.tr_mul(&c_w) + ia_d * c_v + ul * ui;
        // To the parent: rotate the blocks by R, then shift by p.
        let r = local_rot[i];
        let p = local_pos[i];
        let a1 = r * ia_a * r.transpose();
        let b1 = r * ia_b * r.transpose();
        let d1 = r * ia_d * r.transpose();
        let pm = skew(&p);
        let pd1 = pm * d1;
        let pb1t = pm * b1.transpose();
        let parent = &mut articulated[i - 1];
        parent.a += a1 + pb1t + pb1t.transpose() - pd1 * pm;
        parent.b += b1 + pd1;
        parent.d += d1;
        let f_par = r * pa_f;
        let parent_bias = &mut articulated_bias[i - 1];
        parent_bias.ang += r * pa_n + p.cross(&f_par);
        parent_bias.lin += f_par;
    }
    // Pass 3: accelerations, outboard.
    let qdd = &mut ws.qdd.as_mut_slice()[..n];
    let mut dw_p = Vector3::zeros();
    let mut a_p = -chain.gravity_base;
    for i in 0..n {
        let r = &local_rot[i];
        let p = &local_pos[i];
        let c = &bias_acceleration[i];
        let dw = r.tr_mul(&dw_p) + c.ang;
        let a = r.tr_mul(&(a_p + dw_p.cross(p))) + c.lin;
        let u = &aba_u[i];
        let qddi = (aba_bias[i] - u.ang.dot(&dw) - u.lin.dot(&a)) / aba_d[i];
        qdd[i] = qddi;
        let (mut dw, mut a) = (dw, a);
        match bodies[i].kind {
            JointKind::Revolute => dw.z += qddi,
            JointKind::Prismatic => a.z += qddi,
        }
        dw_p = dw;
        a_p = a;
    }
    Ok(())
}

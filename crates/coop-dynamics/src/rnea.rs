use nalgebra::{DVector, Vector3};

use crate::args::check_args;
use crate::spatial::{cross_ez, Force};
use crate::workspace::BodyData;
use crate::{Chain, JointKind, Result, Workspace};

/// Recursive Newton–Euler inverse dynamics τ = M q̈ + C q̇ + G into `ws.tau`
/// (the paper's joint-space model, eq. 8, without the contact term).
pub fn rnea(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q), ("qd", qd), ("qdd", qdd)])?;
    rnea_impl(chain, &mut ws.bodies, &mut ws.tau, q, qd, Some(qdd));
    Ok(())
}

/// Nonlinear effects C(q, q̇) q̇ + G(q) (RNEA at q̈ = 0) into `ws.nonlinear`.
pub fn nonlinear_effects(chain: &Chain, ws: &mut Workspace, q: &[f64], qd: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q), ("qd", qd)])?;
    rnea_impl(chain, &mut ws.bodies, &mut ws.nonlinear, q, qd, None);
    Ok(())
}

/// RNEA in the bodies' local frames (Featherstone's spatial form, with the joint axis = local z).
/// Gravity enters as the base's spatial acceleration −g.
#[inline]
fn rnea_impl(
    chain: &Chain,
    b: &mut BodyData,
    out: &mut DVector<f64>,
    q: &[f64],
    qd: &[f64],
    qdd: Option<&[f64]>,
) {
    let n = chain.dof();
    // Parent's angular velocity, linear velocity, angular and linear (spatial) acceleration.
    let mut w_p = Vector3::zeros();
    let mut v_p = Vector3::zeros();
    let mut dw_p = Vector3::zeros();
    let mut a_p = -chain.gravity_base;
    for (i, body) in chain.bodies.iter().enumerate() {
        let (r, p) = body.local_transform(q[i]);
        let qdi = qd[i];
        let qddi = qdd.map_or(0.0, |x| x[i]);
        let mut w = r.tr_mul(&w_p);
        let mut v = r.tr_mul(&(v_p + w_p.cross(&p)));
        let mut dw = r.tr_mul(&dw_p);
        let mut a = r.tr_mul(&(a_p + dw_p.cross(&p)));
        match body.kind {
            JointKind::Revolute => {
                w.z += qdi;
                dw += cross_ez(&w) * qdi;
                dw.z += qddi;
                a += cross_ez(&v) * qdi;
            }
            JointKind::Prismatic => {
                v.z += qdi;
                a += cross_ez(&w) * qdi;
                a.z += qddi;
            }
        }
        // f = I a + v ×* (I v)
        let ine = &body.inertia;
        let h = &ine.first_moment;
        let n_v = ine.rotational * w + h.cross(&v);
        let f_v = v * ine.mass - h.cross(&w);
        let n_a = ine.rotational * dw + h.cross(&a);
        let f_a = a * ine.mass - h.cross(&dw);
        b.local_force[i] = Force {
            ang: n_a + w.cross(&n_v) + v.cross(&f_v),
            lin: f_a + w.cross(&f_v),
        };
        b.local_rot[i] = r;
        b.local_pos[i] = p;
        w_p = w;
        v_p = v;
        dw_p = dw;
        a_p = a;
    }
    for i in (0..n).rev() {
        let Force { ang: nf, lin: ff } = b.local_force[i];
        out[i] = match chain.bodies[i].kind {
            JointKind::Revolute => nf.z,
            JointKind::Prismatic => ff.z,
        };
        if i > 0 {
            let r = &b.local_rot[i];
            let f_par = r * ff;
            b.local_force[i - 1].ang += r * nf + b.local_pos[i].cross(&f_par);
            b.local_force[i - 1].lin += f_par;
        }
    }
}

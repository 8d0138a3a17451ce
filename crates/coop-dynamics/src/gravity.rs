use nalgebra::Vector3;

use crate::args::check_args;
use crate::{Chain, JointKind, Result, Workspace};

/// Generalised gravity G(q) into `ws.gravity_torque` (the paper's g_r in eq. 8).
///
/// Computed from composite masses and first moments: G_i = axis_iᵀ (h_c,i × (−g_i)) for a
/// revolute joint and m_c,i axis_iᵀ(−g_i) for a prismatic one, where h_c,i and m_c,i are the
/// first moment and mass of everything outboard of joint i and g_i is gravity in body i's frame.
pub fn gravity(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q)])?;
    let n = chain.dof();
    let b = &mut ws.bodies;
    // Forward: gravity in each body's frame, local transforms.
    let mut g = chain.gravity_base;
    for (i, body) in chain.bodies.iter().enumerate() {
        let (r, p) = body.local_transform(q[i]);
        g = r.tr_mul(&g);
        b.local_gravity[i] = g;
        b.local_rot[i] = r;
        b.local_pos[i] = p;
    }
    // Backward: composite mass and first moment, torques.
    let mut mc = 0.0;
    let mut hc = Vector3::zeros();
    for i in (0..n).rev() {
        let body = &chain.bodies[i];
        if i + 1 < n {
            hc = b.local_rot[i + 1] * hc + b.local_pos[i + 1] * mc;
        }
        mc += body.inertia.mass;
        hc += body.inertia.first_moment;
        let gi = &b.local_gravity[i];
        ws.gravity_torque[i] = match body.kind {
            // (h × (−g))_z = (g × h)_z
            JointKind::Revolute => gi.x * hc.y - gi.y * hc.x,
            JointKind::Prismatic => -mc * gi.z,
        };
    }
    Ok(())
}

use crate::args::check_args;
use crate::passes::{base_axes_and_inertias, composite_inertias, mass_matrix_column};
use crate::{Chain, Result, Workspace};

/// Featherstone's composite rigid-body algorithm (CRBA): full symmetric M(q) into
/// `ws.mass_matrix` (the paper's M_r in eq. 8).
///
/// Works in the base frame: the base-kinematics pass gives the spatial axes S_i and the body
/// inertias about the base origin, the composite-inertia pass sums them (plain sums in this
/// frame), and M_ji = S_jᵀ I_c,i S_i for j ≤ i by independent dot products.
pub fn crba(chain: &Chain, ws: &mut Workspace, q: &[f64]) -> Result<()> {
    check_args(chain, ws, &[("q", q)])?;
    let b = &mut ws.bodies;
    base_axes_and_inertias(chain, b, q);
    let m = ws.mass_matrix.as_mut_slice();
    composite_inertias(b, |i, ic, b| {
        let f = ic.times(&b.axis[i]);
        mass_matrix_column(&b.axis, i, &f, m);
    });
    Ok(())
}

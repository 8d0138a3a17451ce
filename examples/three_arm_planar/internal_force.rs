//! The internal-force error of a three-arm run, read back from its MCAP log; shared by `main.rs` and
//! `tests/beyond_three_arm.rs`.
//!
//! The sim logs `/grasp/internal_forces`, the internal part `(I − (Gᵀ)⁺ Gᵀ) λ` of the plant's grasp
//! forces λ. Its target is the internal part of the set-point, `(I − (Gᵀ)⁺ Gᵀ) f_int`, with G (3m×3)
//! the planar rigid-grasp map at the logged object angle θ (rows per grasp: [1, 0, −r_y], [0, 1, r_x],
//! [0, 0, 1], r = R(θ) p_grasp; equal load shares, as the scenario uses).

use std::path::Path;

use coop::system::Object;
use nalgebra::{DMatrix, DVector};

/// The table helpers of the dual_arm_spatial example (loaded once, here).
#[path = "../dual_arm_spatial/report.rs"]
#[allow(dead_code)]
pub mod report;

use report::{fields, messages};

/// Internal-force error statistics of one run: (RMS all, RMS t ≥ from, max t ≥ from), N.
pub fn internal_force_error(
    mcap: &Path,
    object: &Object,
    f_int: &[f64],
    from: f64,
) -> Result<(f64, f64, f64), String> {
    let poses = messages(mcap, "/object/pose")?;
    let forces = messages(mcap, "/grasp/internal_forces")?;
    let names: Vec<&str> = object.grasps.iter().map(|g| g.name.as_str()).collect();
    let m = names.len();
    let fset = DVector::from_column_slice(f_int);
    let (mut s_all, mut n_all, mut s_after, mut n_after, mut max_after) = (0.0, 0, 0.0, 0, 0.0f64);
    for ((tp, pv), (tf, fv)) in poses.iter().zip(&forces) {
        if (tp - tf).abs() > 1e-9 {
            return Err(format!(
                "pose and force samples out of step at t = {tp} / {tf}"
            ));
        }
        let th = fields(pv, &["theta"])[0];
        let (s, c) = th.sin_cos();
        let mut g = DMatrix::<f64>::zeros(3 * m, 3);
        for (i, gr) in object.grasps.iter().enumerate() {
            let p = gr.pose.translation.vector;
            let (rx, ry) = (c * p.x - s * p.y, s * p.x + c * p.y);
            g[(3 * i, 0)] = 1.0;
            g[(3 * i, 2)] = -ry;
            g[(3 * i + 1, 1)] = 1.0;
            g[(3 * i + 1, 2)] = rx;
            g[(3 * i + 2, 2)] = 1.0;
        }
        let gtg = g.transpose() * &g;
        let inv = gtg.try_inverse().ok_or("singular grasp map")?;
        let proj = DMatrix::<f64>::identity(3 * m, 3 * m) - &g * inv * g.transpose();
        let target = &proj * &fset;
        let mut e2 = 0.0;
        for (i, n) in names.iter().enumerate() {
            let f = fields(&fv[*n], &["fx", "fy", "tz"]);
            for k in 0..3 {
                let d = f[k] - target[3 * i + k];
                e2 += d * d;
            }
        }
        s_all += e2;
        n_all += 1;
        if *tp >= from - 1e-9 {
            s_after += e2;
            n_after += 1;
            max_after = max_after.max(e2.sqrt());
        }
    }
    if n_after == 0 {
        return Err("no samples".into());
    }
    Ok((
        (s_all / n_all as f64).sqrt(),
        (s_after / n_after as f64).sqrt(),
        max_after,
    ))
}

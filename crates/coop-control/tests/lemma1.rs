//! Lemma 1 / eq. (2): the settling-time bound for the backstepping error on the nominal plant.
//!
//! With `V = ½(|z1|² + |z2|²)`, eq. (50) gives `V̇ ≤ −λ1 V − λ2 V^γ` with `λ1 = 2 min(κ1, κ2)`,
//! `λ2 = min(l1, l2) 2^γ`, `γ = (1 + γ2)/2` (elementwise: `Σ|z_j|^(γ2+1) ≥ (Σ z_j²)^γ`), so the settling
//! time is at most `T = ln((λ1 V0^(1−γ) + λ2)/λ2) / (λ1 (1 − γ))`.

use crate::common;

use common::*;
use coop_control::*;
use nalgebra::Vector3;

#[test]
fn backstepping_settles_within_the_lemma_1_bound() {
    let gains = BacksteppingGains {
        kappa1: 1.0,
        kappa2: 1.0,
        l1: 2.0,
        l2: 2.0,
        gamma2: 0.75,
    };
    let dt = 1e-4;
    // Nominal plant: no disturbance. Exact model. ε small: the law is the exact one away from z1 = 0.
    let mut ctrl =
        FiniteTimeBackstepping::<3>::new(gains, Alpha1Derivative::Analytic { epsilon: 1e-9 })
            .unwrap();
    let traj = PlanarTrajectory::new(PlanarTrajectoryConfig::paper()).unwrap();
    let mut plant = PlanarPlant::new(
        Vector3::new(0.35, 0.1, -0.2),
        Vector3::new(0.1, -0.1, 0.0),
        |_| Vector3::zeros(),
    );

    let lam1 = 2.0 * gains.kappa1.min(gains.kappa2);
    let gam = 0.5 * (1.0 + gains.gamma2);
    let lam2 = gains.l1.min(gains.l2) * 2f64.powf(gam);

    let mut v0 = None;
    let mut t_bound = 0.0;
    let mut v_at_bound = None;
    let mut v_prev = f64::INFINITY;
    let mut max_rise: f64 = 0.0;
    let mut t_settle = None;
    for k in 0..40_000 {
        let t = k as f64 * dt;
        let r = traj.sample(t).unwrap();
        let u = ctrl
            .step(t, dt, &plant.state(), &r, &plant.model())
            .unwrap();
        let s = Controller::<Vector3<f64>, 3>::signals(&ctrl);
        let v = 0.5 * (s.z1.norm_squared() + s.z2.norm_squared());
        match v0 {
            None => {
                v0 = Some(v);
                t_bound = ((lam1 * v.powf(1.0 - gam) + lam2) / lam2).ln() / (lam1 * (1.0 - gam));
                println!("V0 = {v:.4e}, Lemma 1 bound T = {t_bound:.4} s");
            }
            Some(_) => {
                if v_at_bound.is_none() && t >= t_bound {
                    v_at_bound = Some(v);
                }
            }
        }
        if t_settle.is_none() && v < 1e-12 {
            t_settle = Some(t);
        }
        if v > 1e-12 {
            max_rise = max_rise.max(v - v_prev);
        }
        v_prev = v;
        plant.advance(t, dt, 1, &u);
    }
    let v0 = v0.unwrap();
    let vb = v_at_bound.expect("run shorter than the bound");
    // A pure exponential decay at the same λ1 would leave V0 e^(−λ1 T) at t = T.
    let v_exp = v0 * (-lam1 * t_bound).exp();
    let ts = t_settle.expect("never settled");
    println!("V(T) = {vb:.3e}; exponential-only would give {v_exp:.3e}; V < 1e-12 from t = {ts:.4} s; last V = {v_prev:.3e}");
    assert!(ts <= t_bound, "settled at {ts} s, bound {t_bound} s");
    // At the bound V is at the discrete-time floor: 1e-12 (≈ (l dt)^(1/(1−γ2)) scale, far below V0).
    assert!(vb < 1e-12, "V(T) = {vb}");
    assert!(v_exp > 1e6 * vb);
    // V decreases monotonically while it is above the floor (eq. 50), up to rounding.
    assert!(max_rise <= 1e-15, "V rose by {max_rise}");
}

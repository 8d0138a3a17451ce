//! ODE integrators over a preallocated state vector: fixed-step RK4 (with substeps per control
//! period) and adaptive Dormand–Prince 5(4) with error control. Neither allocates per step.

use serde::{Deserialize, Serialize};

use crate::SimError;

/// A first-order ODE ẋ = f(t, x) on a flat state vector.
pub trait OdeSystem {
    /// Length of the state vector.
    fn dim(&self) -> usize;
    /// Writes f(t, x) into `dxdt`. Must not allocate.
    fn derivative(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), SimError>;
    /// Called after every accepted step (e.g. to project onto constraints). Default: nothing.
    fn after_step(&mut self, _t: f64, _x: &mut [f64]) -> Result<(), SimError> {
        Ok(())
    }
}

/// Which integrator the plant uses (scenario key `simulation.integrator`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorKind {
    /// Classical fixed-step Runge–Kutta 4 with `substeps` steps per control period.
    #[default]
    Rk4,
    /// Adaptive Dormand–Prince 5(4) with `rtol`/`atol`.
    Dopri5,
}

/// Counters of an integrator (for the summary).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct IntegratorStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (Dormand–Prince only).
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
}

/// Classical RK4 with preallocated stage buffers.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
    /// Counters.
    pub stats: IntegratorStats,
}

impl Rk4 {
    /// Allocates buffers for a state of length `n`.
    pub fn new(n: usize) -> Rk4 {
        Rk4 {
            k1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            tmp: vec![0.0; n],
            stats: IntegratorStats::default(),
        }
    }

    /// One RK4 step of size `h` from `t`, in place.
    pub fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        x: &mut [f64],
    ) -> Result<(), SimError> {
        let n = x.len();
        sys.derivative(t, x, &mut self.k1)?;
        for i in 0..n {
            self.tmp[i] = x[i] + 0.5 * h * self.k1[i];
        }
        sys.derivative(t + 0.5 * h, &self.tmp, &mut self.k2)?;
        for i in 0..n {
            self.tmp[i] = x[i] + 0.5 * h * self.k2[i];
        }
        sys.derivative(t + 0.5 * h, &self.tmp, &mut self.k3)?;
        for i in 0..n {
            self.tmp[i] = x[i] + h * self.k3[i];
        }
        sys.derivative(t + h, &self.tmp, &mut self.k4)?;
        for i in 0..n {
            x[i] += h / 6.0 * (self.k1[i] + 2.0 * self.k2[i] + 2.0 * self.k3[i] + self.k4[i]);
        }
        self.stats.steps += 1;
        self.stats.evaluations += 4;
        sys.after_step(t + h, x)
    }

    /// Advances from `t0` to `t1` in `substeps` equal steps.
    pub fn advance<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        substeps: usize,
        x: &mut [f64],
    ) -> Result<(), SimError> {
        let n = substeps.max(1);
        let h = (t1 - t0) / n as f64;
        for k in 0..n {
            self.step(sys, t0 + k as f64 * h, h, x)?;
        }
        Ok(())
    }
}

// Dormand–Prince 5(4) tableau (Dormand & Prince 1980; Hairer, Nørsett & Wanner, Table II.5.2).
/// Nodes c2 … c5 (c6 = c7 = 1).
const C: [f64; 4] = [1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0];
// Rows of the Runge–Kutta matrix: `As[j]` is a_{s, j+1}, the weight of k_{j+1} in stage s.
const A2: [f64; 1] = [1.0 / 5.0];
const A3: [f64; 2] = [3.0 / 40.0, 9.0 / 40.0];
const A4: [f64; 3] = [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0];
const A5: [f64; 4] = [
    19372.0 / 6561.0,
    -25360.0 / 2187.0,
    64448.0 / 6561.0,
    -212.0 / 729.0,
];
const A6: [f64; 5] = [
    9017.0 / 3168.0,
    -355.0 / 33.0,
    46732.0 / 5247.0,
    49.0 / 176.0,
    -5103.0 / 18656.0,
];
/// Fifth-order weights b1, b3, b4, b5, b6 (b2 = b7 = 0).
const B: [f64; 5] = [
    35.0 / 384.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
];
/// Error coefficients b (5th order) − b̂ (4th order): e1, e3, e4, e5, e6, e7 (e2 = 0).
const E: [f64; 6] = [
    71.0 / 57600.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Adaptive Dormand–Prince 5(4) with the standard step-size controller. The first-same-as-last
/// property is not used: `after_step` may project the accepted state, so f is evaluated anew there.
#[derive(Debug, Clone)]
pub struct DormandPrince {
    k: [Vec<f64>; 7],
    tmp: Vec<f64>,
    y5: Vec<f64>,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest allowed step.
    pub h_max: f64,
    /// Smallest allowed step: below it the integration fails (stiff or diverging).
    pub h_min: f64,
    h: f64,
    /// Counters.
    pub stats: IntegratorStats,
}

impl DormandPrince {
    /// Allocates buffers for a state of length `n`.
    pub fn new(n: usize, rtol: f64, atol: f64, h_max: f64) -> DormandPrince {
        DormandPrince {
            k: std::array::from_fn(|_| vec![0.0; n]),
            tmp: vec![0.0; n],
            y5: vec![0.0; n],
            rtol,
            atol,
            h_max,
            h_min: 1e-12,
            h: 0.0,
            stats: IntegratorStats::default(),
        }
    }

    /// The step size the next [`Self::advance`] starts with (0 before the first), s: with the
    /// counters, the integrator's state across control periods.
    pub fn step_size(&self) -> f64 {
        self.h
    }

    /// Sets the step size the next [`Self::advance`] starts with (a restored state).
    pub fn set_step_size(&mut self, h: f64) {
        self.h = h;
    }

    /// Advances `x` from `t0` to exactly `t1` with adaptive steps (the last step is shortened).
    pub fn advance<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        t1: f64,
        x: &mut [f64],
    ) -> Result<(), SimError> {
        let n = x.len();
        let mut t = t0;
        if self.h <= 0.0 {
            self.h = (t1 - t0).min(self.h_max);
        }
        sys.derivative(t, x, &mut self.k[0])?;
        self.stats.evaluations += 1;
        while t < t1 {
            let mut h = self.h.min(self.h_max);
            let last = t + h >= t1 - 1e-15 * t1.abs().max(1.0);
            if last {
                h = t1 - t;
            }
            let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
            for i in 0..n {
                self.tmp[i] = x[i] + h * A2[0] * k1[i];
            }
            sys.derivative(t + C[0] * h, &self.tmp, k2)?;
            for i in 0..n {
                self.tmp[i] = x[i] + h * (A3[0] * k1[i] + A3[1] * k2[i]);
            }
            sys.derivative(t + C[1] * h, &self.tmp, k3)?;
            for i in 0..n {
                self.tmp[i] = x[i] + h * (A4[0] * k1[i] + A4[1] * k2[i] + A4[2] * k3[i]);
            }
            sys.derivative(t + C[2] * h, &self.tmp, k4)?;
            for i in 0..n {
                self.tmp[i] =
                    x[i] + h * (A5[0] * k1[i] + A5[1] * k2[i] + A5[2] * k3[i] + A5[3] * k4[i]);
            }
            sys.derivative(t + C[3] * h, &self.tmp, k5)?;
            for i in 0..n {
                self.tmp[i] = x[i]
                    + h * (A6[0] * k1[i]
                        + A6[1] * k2[i]
                        + A6[2] * k3[i]
                        + A6[3] * k4[i]
                        + A6[4] * k5[i]);
            }
            sys.derivative(t + h, &self.tmp, k6)?;
            for i in 0..n {
                self.y5[i] = x[i]
                    + h * (B[0] * k1[i]
                        + B[1] * k3[i]
                        + B[2] * k4[i]
                        + B[3] * k5[i]
                        + B[4] * k6[i]);
            }
            sys.derivative(t + h, &self.y5, k7)?;
            self.stats.evaluations += 6;
            let mut err2 = 0.0;
            for i in 0..n {
                let e = h
                    * (E[0] * k1[i]
                        + E[1] * k3[i]
                        + E[2] * k4[i]
                        + E[3] * k5[i]
                        + E[4] * k6[i]
                        + E[5] * k7[i]);
                let sc = self.atol + self.rtol * x[i].abs().max(self.y5[i].abs());
                err2 += (e / sc) * (e / sc);
            }
            let err = (err2 / n.max(1) as f64).sqrt();
            if !err.is_finite() {
                return Err(SimError::Diverged(format!(
                    "Dormand–Prince error estimate is not finite at t = {t}"
                )));
            }
            let factor = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            if err <= 1.0 {
                t = if last { t1 } else { t + h };
                x.copy_from_slice(&self.y5);
                sys.after_step(t, x)?;
                // f at the accepted (possibly projected) point; k7 was f before after_step.
                sys.derivative(t, x, k1)?;
                self.stats.evaluations += 1;
                self.stats.steps += 1;
                if !last {
                    self.h = (h * factor).min(self.h_max);
                }
            } else {
                self.stats.rejected += 1;
                self.h = h * factor.min(1.0);
                if self.h < self.h_min {
                    return Err(SimError::Diverged(format!(
                        "Dormand–Prince step fell below {} s at t = {t}",
                        self.h_min
                    )));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic oscillator ẍ = −x.
    struct Osc;
    impl OdeSystem for Osc {
        fn dim(&self) -> usize {
            2
        }
        fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
            dx[0] = x[1];
            dx[1] = -x[0];
            Ok(())
        }
    }

    #[test]
    fn rk4_is_fourth_order() {
        let err = |h: f64| {
            let mut rk = Rk4::new(2);
            let mut x = [1.0, 0.0];
            let n = (1.0 / h).round() as usize;
            rk.advance(&mut Osc, 0.0, 1.0, n, &mut x).unwrap();
            ((x[0] - 1f64.cos()).powi(2) + (x[1] + 1f64.sin()).powi(2)).sqrt()
        };
        let (e1, e2) = (err(0.1), err(0.05));
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.2, "observed order {order}");
    }

    #[test]
    fn dopri_meets_tolerance_and_lands_on_t1() {
        let mut dp = DormandPrince::new(2, 1e-10, 1e-12, 1.0);
        let mut x = [1.0, 0.0];
        for k in 0..10 {
            dp.advance(&mut Osc, k as f64, k as f64 + 1.0, &mut x)
                .unwrap();
        }
        assert!((x[0] - 10f64.cos()).abs() < 1e-8, "{}", x[0]);
        assert!((x[1] + 10f64.sin()).abs() < 1e-8);
        assert!(dp.stats.steps > 10);
    }

    struct Blowup;
    impl OdeSystem for Blowup {
        fn dim(&self) -> usize {
            1
        }
        fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
            dx[0] = x[0] * x[0];
            Ok(())
        }
    }

    #[test]
    fn dopri_reports_finite_time_blowup() {
        // ẋ = x², x(0) = 1 blows up at t = 1.
        let mut dp = DormandPrince::new(1, 1e-8, 1e-10, 0.1);
        let mut x = [1.0];
        assert!(dp.advance(&mut Blowup, 0.0, 2.0, &mut x).is_err());
    }
}

//! Synthetic plants for the tests: `Ω v̇0 + C v0 + Γ = u − F_d(t)` with constant Ω ≠ I (SPD, coupled),
//! constant damping C and gravity-like Γ, integrated by RK4 (planar) or a Lie-group Euler scheme
//! (spatial) with u held over each control period.
#![allow(dead_code)]

use coop_control::{Controller, CoupledModel, ObjectState, ReferenceSample, Signals, Trajectory};
use nalgebra::{Isometry3, Matrix3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3};

/// A planar coupled plant with a disturbance `F_d(t)`.
pub struct PlanarPlant {
    pub omega: Matrix3<f64>,
    pub damping: Matrix3<f64>,
    pub gamma: Vector3<f64>,
    pub fd: fn(f64) -> Vector3<f64>,
    pub x: Vector3<f64>,
    pub v: Vector3<f64>,
}

/// Ω used by the planar tests: SPD, coupled, unequal diagonal.
pub fn planar_omega() -> Matrix3<f64> {
    Matrix3::new(2.0, 0.3, 0.1, 0.3, 1.5, 0.2, 0.1, 0.2, 0.6)
}

/// The paper's environment force `F_d = [0.2 sin t, 0.2 cos t, 0]`.
pub fn paper_fd(t: f64) -> Vector3<f64> {
    Vector3::new(0.2 * t.sin(), 0.2 * t.cos(), 0.0)
}

impl PlanarPlant {
    pub fn new(x: Vector3<f64>, v: Vector3<f64>, fd: fn(f64) -> Vector3<f64>) -> Self {
        Self {
            omega: planar_omega(),
            damping: Matrix3::new(0.4, 0.1, 0.0, -0.1, 0.3, 0.05, 0.0, -0.05, 0.2),
            gamma: Vector3::new(0.0, 2.2 * 9.8, 0.0),
            fd,
            x,
            v,
        }
    }

    /// The model the controller sees (exact).
    pub fn model(&self) -> CoupledModel<3> {
        CoupledModel {
            omega: self.omega,
            psi_v0: self.damping * self.v,
            gamma: self.gamma,
        }
    }

    /// True Θ = −Ω⁻¹ F_d(t).
    pub fn theta(&self, t: f64) -> Vector3<f64> {
        -(self.omega.try_inverse().unwrap() * (self.fd)(t))
    }

    fn accel(&self, t: f64, v: &Vector3<f64>, u: &Vector3<f64>) -> Vector3<f64> {
        self.omega.try_inverse().unwrap() * (u - self.damping * v - self.gamma - (self.fd)(t))
    }

    /// RK4 over `dt` in `n` substeps with u held.
    pub fn advance(&mut self, t: f64, dt: f64, n: usize, u: &Vector3<f64>) {
        let h = dt / n as f64;
        for k in 0..n {
            let t0 = t + k as f64 * h;
            let (x, v) = (self.x, self.v);
            let k1v = self.accel(t0, &v, u);
            let k1x = v;
            let v2 = v + 0.5 * h * k1v;
            let k2v = self.accel(t0 + 0.5 * h, &v2, u);
            let k2x = v2;
            let v3 = v + 0.5 * h * k2v;
            let k3v = self.accel(t0 + 0.5 * h, &v3, u);
            let k3x = v3;
            let v4 = v + h * k3v;
            let k4v = self.accel(t0 + h, &v4, u);
            let k4x = v4;
            self.x = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            self.v = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        }
    }

    pub fn state(&self) -> ObjectState<Vector3<f64>, 3> {
        ObjectState {
            pose: self.x,
            velocity: self.v,
        }
    }
}

/// Per-step record of a closed-loop run.
pub struct Run<const D: usize> {
    pub t: Vec<f64>,
    pub e: Vec<SVector<f64, D>>,
    pub sigma: Vec<SVector<f64, D>>,
    pub u: Vec<SVector<f64, D>>,
    pub theta_hat: Vec<SVector<f64, D>>,
    pub theta: Vec<SVector<f64, D>>,
    pub z2: Vec<SVector<f64, D>>,
}

impl<const D: usize> Run<D> {
    fn new() -> Self {
        Self {
            t: vec![],
            e: vec![],
            sigma: vec![],
            u: vec![],
            theta_hat: vec![],
            theta: vec![],
            z2: vec![],
        }
    }

    /// Appends the sample at `t`: the controller's signals, its output `u` and the true Θ.
    fn record(&mut self, t: f64, sg: &Signals<D>, u: SVector<f64, D>, theta: SVector<f64, D>) {
        self.t.push(t);
        self.e.push(sg.e);
        self.sigma.push(sg.sigma);
        self.u.push(u);
        self.theta_hat.push(sg.theta_hat);
        self.theta.push(theta);
        self.z2.push(sg.z2);
    }

    /// Max over samples with t ≥ t0 of the largest |component| of `f(sample)`.
    pub fn max_after(&self, t0: f64, f: impl Fn(usize) -> f64) -> f64 {
        (0..self.t.len())
            .filter(|&k| self.t[k] >= t0)
            .map(f)
            .fold(0.0, f64::max)
    }

    /// RMS of ‖e‖ over samples with t ≥ t0, position components `range`.
    pub fn rms_error(&self, t0: f64, range: std::ops::Range<usize>) -> f64 {
        let mut s = 0.0;
        let mut n = 0;
        for k in 0..self.t.len() {
            if self.t[k] >= t0 {
                s += range.clone().map(|i| self.e[k][i].powi(2)).sum::<f64>();
                n += 1;
            }
        }
        (s / n as f64).sqrt()
    }
}

/// Closed loop on the planar plant: control period `dt`, 4 RK4 substeps, `steps` steps.
pub fn run_planar<C: Controller<Vector3<f64>, 3>>(
    ctrl: &mut C,
    plant: &mut PlanarPlant,
    traj: &impl Trajectory<Vector3<f64>, 3>,
    dt: f64,
    steps: usize,
) -> Run<3> {
    let mut run = Run::new();
    for k in 0..steps {
        let t = k as f64 * dt;
        let r = traj.sample(t).unwrap();
        let u = ctrl
            .step(t, dt, &plant.state(), &r, &plant.model())
            .unwrap();
        run.record(t, ctrl.signals(), u, plant.theta(t));
        plant.advance(t, dt, 4, &u);
    }
    run
}

/// A spatial coupled plant: pose (p, R), twist v = [ṗ; ω] (world), `Ω v̇ + C v + Γ = u − F_d(t)`.
pub struct SpatialPlant {
    pub omega: SMatrix<f64, 6, 6>,
    pub damping: SMatrix<f64, 6, 6>,
    pub gamma: SVector<f64, 6>,
    pub fd: fn(f64) -> SVector<f64, 6>,
    pub pose: Isometry3<f64>,
    pub v: SVector<f64, 6>,
}

pub fn spatial_fd(t: f64) -> SVector<f64, 6> {
    SVector::<f64, 6>::from_column_slice(&[
        0.2 * t.sin(),
        0.2 * t.cos(),
        0.1 * (0.5 * t).sin(),
        0.02 * t.cos(),
        0.03 * (0.7 * t).sin(),
        -0.02 * t.sin(),
    ])
}

impl SpatialPlant {
    pub fn new(pose: Isometry3<f64>, fd: fn(f64) -> SVector<f64, 6>) -> Self {
        let mut a = SMatrix::<f64, 6, 6>::identity();
        for i in 0..6 {
            for j in 0..6 {
                a[(i, j)] += 0.05 * ((i * 7 + j * 3) % 5) as f64;
            }
        }
        let omega = a * a.transpose()
            + SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from_column_slice(&[
                1.0, 1.0, 1.0, 0.1, 0.1, 0.1,
            ]));
        let mut gamma = SVector::<f64, 6>::zeros();
        gamma[2] = 2.0 * 9.8;
        Self {
            omega,
            damping: SMatrix::<f64, 6, 6>::identity() * 0.2,
            gamma,
            fd,
            pose,
            v: SVector::zeros(),
        }
    }

    pub fn model(&self) -> CoupledModel<6> {
        CoupledModel {
            omega: self.omega,
            psi_v0: self.damping * self.v,
            gamma: self.gamma,
        }
    }

    pub fn theta(&self, t: f64) -> SVector<f64, 6> {
        -(self.omega.try_inverse().unwrap() * (self.fd)(t))
    }

    /// Lie-group semi-implicit Euler in `n` substeps: v ← v + h a; p ← p + h ṗ; R ← Exp(h ω) R.
    pub fn advance(&mut self, t: f64, dt: f64, n: usize, u: &SVector<f64, 6>) {
        let h = dt / n as f64;
        let inv = self.omega.try_inverse().unwrap();
        for k in 0..n {
            let tk = t + k as f64 * h;
            let a = inv * (u - self.damping * self.v - self.gamma - (self.fd)(tk));
            self.v += h * a;
            let p =
                self.pose.translation.vector + h * Vector3::new(self.v[0], self.v[1], self.v[2]);
            let w = Vector3::new(self.v[3], self.v[4], self.v[5]);
            let r = UnitQuaternion::from_scaled_axis(w * h) * self.pose.rotation;
            self.pose = Isometry3::from_parts(Translation3::from(p), r);
        }
    }

    pub fn state(&self) -> ObjectState<Isometry3<f64>, 6> {
        ObjectState {
            pose: self.pose,
            velocity: self.v,
        }
    }
}

/// Closed loop on the spatial plant: period `dt`, `sub` substeps.
pub fn run_spatial<C: Controller<Isometry3<f64>, 6>>(
    ctrl: &mut C,
    plant: &mut SpatialPlant,
    traj: &impl Trajectory<Isometry3<f64>, 6>,
    dt: f64,
    sub: usize,
    steps: usize,
) -> Run<6> {
    let mut run = Run::new();
    for k in 0..steps {
        let t = k as f64 * dt;
        let r: ReferenceSample<Isometry3<f64>, 6> = traj.sample(t).unwrap();
        let u = ctrl
            .step(t, dt, &plant.state(), &r, &plant.model())
            .unwrap();
        run.record(t, ctrl.signals(), u, plant.theta(t));
        plant.advance(t, dt, sub, &u);
    }
    run
}

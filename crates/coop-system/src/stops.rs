//! Joint stops of the constrained plant: the URDF position limits as unilateral constraints (hard
//! stops, no restitution). A stopped joint j of arm i is a constraint e_jᵀ q̈_i = a_j on the arm
//! alone, eliminated inside the arm before the grasps are solved: with Z = M⁻¹ E and
//! S = Eᵀ M⁻¹ E (E the stopped joints' columns of the identity),
//!
//! ```text
//! q̈_free ← q̈_free + Z S⁻¹ (a − Eᵀ q̈_free),   Y ← Y − Z S⁻¹ Eᵀ Y,   D_i = J Y
//! ```
//!
//! (the arm's inverse inertia restricted to the free joints; Gauss's principle), so that the
//! object-level solve of the plant runs unchanged and q̈_j = a_j exactly. In an evaluation a_j =
//! −α q̇_j − β (q_j − limit) (the grasps' Baumgarte gains, so that a joint beyond its stop is pulled
//! back onto it); after an accepted step an inelastic impact ([`StopMode::Impact`]) takes away,
//! with impulses through the same elimination, the velocity that would carry a joint past its
//! stop in the next step ([`ArmStops::impacting`]): no restitution, and a joint never passes its
//! stop by more than the change of its acceleration within one step.
//!
//! The URDF velocity limits (when on, [`crate::ConstrainedPlant::set_velocity_limits`]) are
//! unilateral constraints of the same form on the joint's velocity, a speed governor of the
//! drive: a joint moving at or beyond |q̇_j| = v_max (within [`VELOCITY_TOLERANCE`]) outwards is
//! locked with a_j = −α (q̇_j ∓ v_max), released when its torque would accelerate the joint
//! (the governor only brakes), and an impact after an accepted step takes a joint that ended the
//! step faster than its limit back to it. A position stop takes precedence over a velocity lock.

use coop_dynamics::{Chain, Workspace};
use nalgebra::{DMatrix, DVector};

use coop_linalg::dense as linalg;

/// A joint counts as at its stop within this distance of the limit (rad or m).
pub const STOP_TOLERANCE: f64 = 1e-9;

/// Relative compliance of the stops (see [`ArmStops::eliminate`]): q̈_j meets its target to about
/// this fraction of the stop torque's effect.
const STOP_REGULARISATION: f64 = 1e-9;

/// A stop torque (or impulse) pulling by more than this (N m, N; N m s) is released.
const PULL_TOLERANCE: f64 = 1e-10;

/// A joint counts as at its velocity limit within this speed of it (rad/s or m/s).
pub const VELOCITY_TOLERANCE: f64 = 1e-9;

/// What an evaluation of the plant computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum StopMode {
    /// Accelerations under the applied torques.
    Acceleration,
    /// The velocity jumps of an inelastic impact (no forces).
    Impact,
}

/// One arm's stops and the scratch of their elimination (allocated once).
#[derive(Debug, Clone)]
pub(crate) struct ArmStops {
    lower: Vec<Option<f64>>,
    upper: Vec<Option<f64>>,
    /// URDF velocity limits (> 0), or none.
    vmax: Vec<Option<f64>>,
    /// +1 stopped at the upper limit, −1 at the lower, 0 free.
    active: Vec<i8>,
    /// Whether joint j's lock is a velocity limit (`active` its sign: +1 at +v_max).
    vlock: Vec<bool>,
    /// The position stops only (`active` without the velocity locks), what
    /// [`crate::ConstrainedPlant::stopped_joints`] reports.
    position: Vec<i8>,
    idx: Vec<usize>,
    z: DMatrix<f64>,
    zc: DVector<f64>,
    s: Vec<f64>,
    b: Vec<f64>,
    /// The velocity each joint of an impact keeps ([`ArmStops::impacting`]).
    keep: Vec<f64>,
}

impl ArmStops {
    /// The stops of a chain (its URDF position limits).
    pub(crate) fn new(chain: &Chain) -> ArmStops {
        let mut s = ArmStops::empty(chain.dof());
        for (j, l) in chain.joint_limits().iter().enumerate() {
            s.lower[j] = l.lower;
            s.upper[j] = l.upper;
            s.vmax[j] = l.velocity.filter(|&v| v > 0.0 && v.is_finite());
        }
        s
    }

    /// `n` joints without limits.
    pub(crate) fn empty(n: usize) -> ArmStops {
        ArmStops {
            lower: vec![None; n],
            upper: vec![None; n],
            vmax: vec![None; n],
            active: vec![0; n],
            vlock: vec![false; n],
            position: vec![0; n],
            idx: Vec::with_capacity(n),
            z: DMatrix::zeros(n, n),
            zc: DVector::zeros(n),
            s: vec![0.0; n * n],
            b: vec![0.0; n],
            keep: vec![0.0; n],
        }
    }

    /// Chooses the stopped joints of an evaluation at (q, q̇): with `on`, every joint at or beyond
    /// a position limit (within [`STOP_TOLERANCE`]); with `velocity`, every other joint moving
    /// at or beyond its velocity limit (within [`VELOCITY_TOLERANCE`]). `true` when any is.
    pub(crate) fn select(&mut self, on: bool, velocity: bool, q: &[f64], qd: &[f64]) -> bool {
        self.idx.clear();
        for j in 0..self.active.len() {
            let mut a = 0i8;
            if on {
                if self.upper[j].is_some_and(|hi| q[j] >= hi - STOP_TOLERANCE) {
                    a = 1;
                } else if self.lower[j].is_some_and(|lo| q[j] <= lo + STOP_TOLERANCE) {
                    a = -1;
                }
            }
            self.position[j] = a;
            // An impact solve after a selection (a contact's impulse) stops the joint.
            self.keep[j] = 0.0;
            self.vlock[j] = false;
            if a == 0 && velocity {
                if let Some(v) = self.vmax[j] {
                    if qd[j] >= v - VELOCITY_TOLERANCE {
                        a = 1;
                    } else if qd[j] <= -v + VELOCITY_TOLERANCE {
                        a = -1;
                    }
                    if a != 0 {
                        // ... and keeps a velocity-limited joint at its limit.
                        self.vlock[j] = true;
                        self.keep[j] = f64::from(a) * v;
                    }
                }
            }
            self.active[j] = a;
            if a != 0 {
                self.idx.push(j);
            }
        }
        !self.idx.is_empty()
    }

    /// Whether an impact is due before the end of the next step of length `h`: a joint moving
    /// into a stop that it is at, or would pass by then at its velocity and acceleration `qdd`
    /// (the last evaluation's). Selects those joints, each with the velocity it keeps: zero at the
    /// stop, else the one that takes it onto the stop at the end of the step (velocity-level time
    /// stepping of the stop, `q + h q̇⁺ + h²/2 q̈ = limit`), never more than it had. With
    /// `velocity`, also every other joint faster than its velocity limit (beyond
    /// [`VELOCITY_TOLERANCE`]), which keeps its limit. `on` selects the position stops.
    pub(crate) fn impacting(
        &mut self,
        on: bool,
        velocity: bool,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        h: f64,
    ) -> bool {
        self.idx.clear();
        for j in 0..self.active.len() {
            let mut a = 0i8;
            let predicted = q[j] + h * qd[j] + 0.5 * h * h * qdd[j];
            let mut keep = 0.0;
            let (upper, lower) = if on {
                (self.upper[j], self.lower[j])
            } else {
                (None, None)
            };
            if let Some(hi) = upper.filter(|&hi| qd[j] > 0.0 && predicted > hi) {
                a = 1;
                if q[j] < hi - STOP_TOLERANCE && h > 0.0 {
                    keep = ((hi - q[j]) / h - 0.5 * h * qdd[j].max(0.0)).clamp(0.0, qd[j]);
                }
            } else if let Some(lo) = lower.filter(|&lo| qd[j] < 0.0 && predicted < lo) {
                a = -1;
                if q[j] > lo + STOP_TOLERANCE && h > 0.0 {
                    keep = ((lo - q[j]) / h - 0.5 * h * qdd[j].min(0.0)).clamp(qd[j], 0.0);
                }
            }
            self.position[j] = a;
            self.vlock[j] = false;
            if a == 0 && velocity {
                if let Some(v) = self.vmax[j] {
                    if qd[j] > v + VELOCITY_TOLERANCE {
                        a = 1;
                    } else if qd[j] < -v - VELOCITY_TOLERANCE {
                        a = -1;
                    }
                    if a != 0 {
                        self.vlock[j] = true;
                        keep = f64::from(a) * v;
                    }
                }
            }
            self.active[j] = a;
            self.keep[j] = keep;
            if a != 0 {
                self.idx.push(j);
            }
        }
        !self.idx.is_empty()
    }

    /// After an impact with velocities `qd`: keeps every selected joint at the velocity it has,
    /// and selects every other joint faster than its velocity limit (beyond
    /// [`VELOCITY_TOLERANCE`]), to be taken back to it. `true` when one was added.
    pub(crate) fn exceeding(&mut self, qd: &[f64]) -> bool {
        let mut added = false;
        for j in 0..self.active.len() {
            if self.active[j] != 0 {
                self.keep[j] = qd[j];
                continue;
            }
            let Some(v) = self.vmax[j] else {
                continue;
            };
            let a = if qd[j] > v + VELOCITY_TOLERANCE {
                1
            } else if qd[j] < -v - VELOCITY_TOLERANCE {
                -1
            } else {
                continue;
            };
            self.active[j] = a;
            self.vlock[j] = true;
            self.keep[j] = f64::from(a) * v;
            self.idx.push(j);
            added = true;
        }
        added
    }

    pub(crate) fn any_active(&self) -> bool {
        !self.idx.is_empty()
    }

    /// The position stops of the last selection (+1 upper, −1 lower, 0 free; velocity locks not
    /// included).
    pub(crate) fn position_stops(&self) -> &[i8] {
        &self.position
    }

    /// Eliminates the stopped joints (module documentation): `qdd_free`, `y` (M⁻¹ Jᵀ) and `tt`
    /// (J M⁻¹ Jᵀ) as the arm's block computed them without stops, `l` scratch (n×n). `false`
    /// when M or S is not positive definite.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn eliminate(
        &mut self,
        m: &DMatrix<f64>,
        q: &[f64],
        qd: &[f64],
        (alpha, beta): (f64, f64),
        mode: StopMode,
        l: &mut DMatrix<f64>,
        j: &DMatrix<f64>,
        qdd_free: &mut DVector<f64>,
        y: &mut DMatrix<f64>,
        tt: &mut DMatrix<f64>,
    ) -> bool {
        l.copy_from(m);
        if !linalg::cholesky_in_place(l) {
            return false;
        }
        let k = self.idx.len();
        for (c, &jn) in self.idx.iter().enumerate() {
            self.zc.fill(0.0);
            self.zc[jn] = 1.0;
            linalg::cholesky_solve_vector(l, &mut self.zc);
            self.z.column_mut(c).copy_from(&self.zc);
        }
        let mut diag = 0.0f64;
        for a in 0..k {
            for c in 0..k {
                self.s[a * k + c] = self.z[(self.idx[a], c)];
            }
            diag = diag.max(self.s[a * k + a]);
        }
        // A relative compliance of STOP_REGULARISATION keeps D_i = J M⁻¹ Jᵀ positive definite when
        // the stops leave the arm fewer free joints than its grasp has rows (every joint stopped:
        // the grasp constraints become redundant with the stops).
        for a in 0..k {
            self.s[a * k + a] += STOP_REGULARISATION * diag;
        }
        if !small_cholesky(&mut self.s[..k * k], k) {
            return false;
        }
        // q̈_free += Z S⁻¹ (a − Eᵀ q̈_free)
        for (a, &jn) in self.idx.iter().enumerate() {
            let limit = if self.active[jn] > 0 {
                self.upper[jn]
            } else {
                self.lower[jn]
            }
            .unwrap_or(q[jn]);
            let target = match mode {
                // A velocity lock: q̈_j = −α (q̇_j − ±v_max).
                StopMode::Acceleration if self.vlock[jn] => -alpha * (qd[jn] - self.keep[jn]),
                StopMode::Acceleration => -alpha * qd[jn] - beta * (q[jn] - limit),
                StopMode::Impact => self.keep[jn] - qd[jn],
            };
            self.b[a] = target - qdd_free[jn];
        }
        small_cholesky_solve(&self.s[..k * k], k, &mut self.b[..k]);
        for a in 0..k {
            qdd_free.axpy(self.b[a], &self.z.column(a), 1.0);
        }
        // Y ← Y − Z S⁻¹ Eᵀ Y, column by column.
        for c in 0..y.ncols() {
            for (a, &jn) in self.idx.iter().enumerate() {
                self.b[a] = y[(jn, c)];
            }
            small_cholesky_solve(&self.s[..k * k], k, &mut self.b[..k]);
            for a in 0..k {
                let f = self.b[a];
                for r in 0..y.nrows() {
                    y[(r, c)] -= f * self.z[(r, a)];
                }
            }
        }
        linalg::mm(tt, 1.0, j, y, 0.0);
        true
    }

    /// After a solve: releases every stop whose torque μ = (M q̈ + h − τ + Jᵀ λ)_j pulls (for an
    /// impact, `tau` None: μ = (M Δq̇ + Jᵀ Λ)_j); `true` when any was released.
    pub(crate) fn release_pulling(
        &mut self,
        ws: &Workspace,
        j: &DMatrix<f64>,
        qdd: &[f64],
        lambda: &[f64],
        tau: Option<&[f64]>,
    ) -> bool {
        let mut released = false;
        let m = &ws.mass_matrix;
        let n = qdd.len();
        for jn in 0..n {
            let a = self.active[jn];
            if a == 0 {
                continue;
            }
            let mut mu = 0.0;
            for c in 0..n {
                mu += m[(jn, c)] * qdd[c];
            }
            if let Some(tau) = tau {
                mu += ws.nonlinear[jn] - tau[jn];
            }
            for (k, l) in lambda.iter().enumerate() {
                mu += j[(k, jn)] * l;
            }
            if f64::from(a) * mu > PULL_TOLERANCE {
                self.active[jn] = 0;
                self.position[jn] = 0;
                self.vlock[jn] = false;
                released = true;
            }
        }
        if released {
            self.idx.clear();
            for jn in 0..n {
                if self.active[jn] != 0 {
                    self.idx.push(jn);
                }
            }
        }
        released
    }
}

/// In-place Cholesky of a k×k row-major symmetric matrix (lower factor); `false` if not positive
/// definite.
fn small_cholesky(a: &mut [f64], k: usize) -> bool {
    for c in 0..k {
        let mut d = a[c * k + c];
        for p in 0..c {
            d -= a[c * k + p] * a[c * k + p];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[c * k + c] = d;
        for r in c + 1..k {
            let mut v = a[r * k + c];
            for p in 0..c {
                v -= a[r * k + p] * a[c * k + p];
            }
            a[r * k + c] = v / d;
        }
    }
    true
}

/// Solves L Lᵀ x = b in place with the factor of [`small_cholesky`].
fn small_cholesky_solve(l: &[f64], k: usize, b: &mut [f64]) {
    for r in 0..k {
        let mut v = b[r];
        for p in 0..r {
            v -= l[r * k + p] * b[p];
        }
        b[r] = v / l[r * k + r];
    }
    for r in (0..k).rev() {
        let mut v = b[r];
        for p in r + 1..k {
            v -= l[p * k + r] * b[p];
        }
        b[r] = v / l[r * k + r];
    }
}

//! An exact shortcut for the reduced program (`reduced.rs`), tried before clarabel.
//!
//! The reduced program `min ½ yᵀ H y + gᵀ y  s.t.  A y + s = b, s ∈ K` (K: nonnegative rows,
//! then 3-row second-order cones; H positive definite) has a unique minimiser. Its KKT
//! conditions on a guessed active set S (linear rows with s_r = 0, cones with s on their
//! boundary s₀ = ‖s₁‖ > 0) are a small nonlinear system in y and one multiplier per member of S:
//!
//! ```text
//! H y + g + Σ_{r∈S} λ_r a_r + Σ_{j∈S} ν_j A_jᵀ u_j = 0,   u_j = (1, −s₁/‖s₁‖)   (z_j = ν_j u_j)
//! a_rᵀ y = b_r                                            (linear rows of S)
//! ‖s₁‖ − s₀ = 0,  s = b_j − A_j y                         (cones of S)
//! ```
//!
//! solved by Newton's method (its Jacobian is the symmetric KKT matrix with the cones'
//! curvature `ν_j A_jᵀ D_j A_j`, `D_j = blockdiag(0, (I − ŝ₁ŝ₁ᵀ)/‖s₁‖)`). The candidate is
//! accepted only when it satisfies every KKT condition of the whole program: the residuals
//! below [`TOL`], every multiplier λ_r, ν_j ≥ 0 (then every z lies in its dual cone and sᵀz = 0
//! exactly), every other row's slack in its cone (s_r ≥ 0, s₀ ≥ ‖s₁‖, against the right-hand
//! sides already tightened by the feasibility margin). A strictly convex program has one point
//! that does, its minimiser: the candidate is that split, to a tighter accuracy than clarabel's
//! tolerances. Otherwise clarabel solves the program as before.
//!
//! The guesses depend only on the step's own values (so a step's split does not depend on the
//! steps before it, and a simulation restored from a snapshot continues bit for bit): first the
//! unconstrained minimiser `H y = −g` (accepted as it is when it keeps every row), then each of
//! the (at most [`SINGLES`]) constraints it violates farthest alone, and once more with the
//! constraints that candidate violates added and those with a negative multiplier dropped.
//! This is no interior-point method and no general active-set solver: a few guesses, each
//! verified, then clarabel.

use nalgebra::DMatrix;

/// Relative residual of the KKT equations at which a candidate counts as solved (clarabel's
/// tolerances on the reduced program are 1e-10).
const TOL: f64 = 1e-12;
/// Newton iterations per guessed set.
const NEWTON: usize = 30;
/// Violated constraints of the unconstrained minimiser tried as single-member sets.
const SINGLES: usize = 3;

/// The candidate's buffers (all preallocated) and its last answer.
#[derive(Debug)]
pub(super) struct ActiveSet {
    k: usize,
    nonneg: usize,
    socs: usize,
    /// The guessed set's constraints (nonnegative rows by index, then cones: `nonneg + j`),
    /// their multipliers, and the next set to try (see [`Self::check`]).
    list: Vec<usize>,
    next: Vec<usize>,
    /// The constraints the unconstrained minimiser violates, by distance, farthest first.
    order: Vec<(f64, usize)>,
    /// The unconstrained minimiser.
    y0: Vec<f64>,
    mult: Vec<f64>,
    /// Newton's matrix (k + |S| ≤ 2k square) and right-hand side / step.
    jac: DMatrix<f64>,
    rhs: Vec<f64>,
    /// Per cone of the set: u_j (3) and ‖s₁‖.
    u: Vec<[f64; 3]>,
    r: Vec<f64>,
    /// The answer: y (k), s and z (rows of A).
    pub(super) y: Vec<f64>,
    pub(super) s: Vec<f64>,
    pub(super) z: Vec<f64>,
}

impl ActiveSet {
    pub(super) fn new(k: usize, nonneg: usize, rows: usize) -> ActiveSet {
        let socs = (rows - nonneg) / 3;
        let n = nonneg + socs;
        ActiveSet {
            k,
            nonneg,
            socs,
            list: Vec::with_capacity(n),
            next: Vec::with_capacity(n),
            order: Vec::with_capacity(n),
            y0: vec![0.0; k],
            mult: vec![0.0; n],
            jac: DMatrix::zeros(2 * k, 2 * k),
            rhs: vec![0.0; 2 * k],
            u: vec![[0.0; 3]; socs],
            r: vec![0.0; socs],
            y: vec![0.0; k],
            s: vec![0.0; rows],
            z: vec![0.0; rows],
        }
    }

    /// Tries the guessed sets on the program (H: k×k, read symmetrised; A: rows×k). True: the
    /// verified minimiser is in `y`, `s`, `z`.
    pub(super) fn solve(
        &mut self,
        h: &DMatrix<f64>,
        g: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
    ) -> bool {
        let k = self.k;
        // The unconstrained minimiser: H y = −g.
        for c in 0..k {
            for r in 0..k {
                self.jac[(r, c)] = 0.5 * (h[(r, c)] + h[(c, r)]);
            }
            self.rhs[c] = -g[c];
        }
        if !lu_solve(&mut self.jac, k, &mut self.rhs) {
            return false;
        }
        self.y0.copy_from_slice(&self.rhs[..k]);
        self.y.copy_from_slice(&self.y0);
        self.list.clear();
        if self.check(a, b, true) {
            return true;
        }
        // The constraints it violates, farthest first, one at a time; each candidate that
        // fails once more with the constraints it violates added and those with a negative
        // multiplier dropped.
        let scale_b = 1.0 + inf_norm(b);
        for t in 0..self.order.len().min(SINGLES) {
            self.list.clear();
            self.list.push(self.order[t].1);
            self.y.copy_from_slice(&self.y0);
            for _ in 0..2 {
                if !self.newton(h, g, a, b, scale_b) {
                    break;
                }
                if self.check(a, b, false) {
                    return true;
                }
                if self.next.is_empty() || self.next.len() > k {
                    break;
                }
                self.list.clear();
                self.list.extend_from_slice(&self.next);
            }
        }
        false
    }

    /// The slacks s = b − A y of every row at the current y.
    fn slacks(&mut self, a: &DMatrix<f64>, b: &[f64]) {
        for (r, s) in self.s.iter_mut().enumerate() {
            *s = b[r] - (0..self.k).map(|c| a[(r, c)] * self.y[c]).sum::<f64>();
        }
    }

    /// Checks the candidate (y, the multipliers of `list`) against the whole program's KKT
    /// conditions; fills s and z when it holds. Otherwise `next` is the set with the
    /// constraints it violates added and those with a negative multiplier dropped; with
    /// `order`, the violated constraints are also listed by their distance (the violation over
    /// the norm of the constraint's rows in A), farthest first.
    fn check(&mut self, a: &DMatrix<f64>, b: &[f64], order: bool) -> bool {
        self.slacks(a, b);
        if !self.s.iter().all(|v| v.is_finite()) {
            self.next.clear();
            return false;
        }
        self.next.clear();
        if order {
            self.order.clear();
        }
        let mut ok = true;
        for (p, &c) in self.list.iter().enumerate() {
            // Not `< 0`: a NaN fails.
            if self.mult[p] >= 0.0 {
                self.next.push(c);
            } else {
                ok = false;
            }
            if c >= self.nonneg {
                // The cone's other sheet (s₀ = −‖s₁‖ also solves ‖s₁‖ = |s₀|).
                ok &= self.s[self.nonneg + 3 * (c - self.nonneg)] >= 0.0;
            }
        }
        for c in 0..self.nonneg + self.socs {
            if self.list.contains(&c) {
                // In the set: s_r = 0 (or s₀ = ‖s₁‖) to the residual, by construction.
                continue;
            }
            let (violation, r0, rows) = if c < self.nonneg {
                (-self.s[c], c, 1)
            } else {
                let r = self.nonneg + 3 * (c - self.nonneg);
                let s = &self.s[r..r + 3];
                ((s[1] * s[1] + s[2] * s[2]).sqrt() - s[0], r, 3)
            };
            if violation > 0.0 || violation.is_nan() {
                ok = false;
                self.next.push(c);
                if order {
                    let mut norm2 = 0.0;
                    for r in r0..r0 + rows {
                        norm2 += (0..self.k).map(|i| a[(r, i)] * a[(r, i)]).sum::<f64>();
                    }
                    self.order
                        .push((violation / norm2.sqrt().max(f64::MIN_POSITIVE), c));
                }
            }
        }
        if order {
            self.order
                .sort_unstable_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        }
        if !ok {
            return false;
        }
        self.z.fill(0.0);
        for (p, &c) in self.list.iter().enumerate() {
            if c < self.nonneg {
                self.z[c] = self.mult[p];
            } else {
                let (j, r) = (c - self.nonneg, self.nonneg + 3 * (c - self.nonneg));
                for i in 0..3 {
                    self.z[r + i] = self.mult[p] * self.u[j][i];
                }
            }
        }
        true
    }

    /// Newton's method on the KKT equations of the guessed set (`list`), from the current y and
    /// zero multipliers. True when the residuals fall below [`TOL`].
    fn newton(
        &mut self,
        h: &DMatrix<f64>,
        g: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
        scale_b: f64,
    ) -> bool {
        let (k, na) = (self.k, self.list.len());
        if na > k {
            return false;
        }
        let n = k + na;
        self.mult[..na].fill(0.0);
        let scale_g = 1.0 + inf_norm(g);
        for _ in 0..NEWTON {
            // Per cone of the set: s, ‖s₁‖, u.
            let mut res_p = 0.0f64;
            for (p, &c) in self.list.iter().enumerate() {
                if c < self.nonneg {
                    let ay: f64 = (0..k).map(|i| a[(c, i)] * self.y[i]).sum();
                    self.rhs[k + p] = b[c] - ay; // −F2 = s_r
                } else {
                    let j = c - self.nonneg;
                    let r0 = self.nonneg + 3 * j;
                    let mut s = [0.0; 3];
                    for (i, si) in s.iter_mut().enumerate() {
                        *si = b[r0 + i] - (0..k).map(|q| a[(r0 + i, q)] * self.y[q]).sum::<f64>();
                    }
                    let r = (s[1] * s[1] + s[2] * s[2]).sqrt();
                    if r.is_nan() || r <= 1e-12 * scale_b {
                        return false;
                    }
                    self.r[j] = r;
                    self.u[j] = [1.0, -s[1] / r, -s[2] / r];
                    self.rhs[k + p] = s[0] - r; // −F3
                }
                res_p = res_p.max(self.rhs[k + p].abs());
            }
            // F1 = H y + g + Σ mult_p (A_pᵀ u_p); the matrix's (1,1) block and border.
            let mut hy_norm = 0.0f64;
            for r in 0..k {
                let hy: f64 = (0..k)
                    .map(|c| 0.5 * (h[(r, c)] + h[(c, r)]) * self.y[c])
                    .sum();
                hy_norm = hy_norm.max(hy.abs());
                self.rhs[r] = -(hy + g[r]);
                for c in 0..k {
                    self.jac[(r, c)] = 0.5 * (h[(r, c)] + h[(c, r)]);
                }
            }
            for (p, &c) in self.list.iter().enumerate() {
                let m = self.mult[p];
                if c < self.nonneg {
                    for i in 0..k {
                        let v = a[(c, i)];
                        self.rhs[i] -= m * v;
                        self.jac[(i, k + p)] = v;
                        self.jac[(k + p, i)] = v;
                    }
                } else {
                    let j = c - self.nonneg;
                    let r0 = self.nonneg + 3 * j;
                    let (u, r) = (self.u[j], self.r[j]);
                    for i in 0..k {
                        let v: f64 = (0..3).map(|q| a[(r0 + q, i)] * u[q]).sum();
                        self.rhs[i] -= m * v;
                        self.jac[(i, k + p)] = v;
                        self.jac[(k + p, i)] = v;
                    }
                    // ν A_jᵀ D_j A_j with D_j = (I − ŝŝᵀ)/‖s₁‖ on the cone's last two rows
                    // (ŝ = −(u₁, u₂)).
                    let w = m / r;
                    for c1 in 0..k {
                        let (a1, a2) = (a[(r0 + 1, c1)], a[(r0 + 2, c1)]);
                        let proj1 = a1 * u[1] + a2 * u[2];
                        let (d1, d2) = (a1 - u[1] * proj1, a2 - u[2] * proj1);
                        for c2 in 0..k {
                            let (b1, b2) = (a[(r0 + 1, c2)], a[(r0 + 2, c2)]);
                            self.jac[(c2, c1)] += w * (b1 * d1 + b2 * d2);
                        }
                    }
                }
            }
            for p in 0..na {
                for q in 0..na {
                    self.jac[(k + p, k + q)] = 0.0;
                }
            }
            let res_d = inf_norm(&self.rhs[..k]);
            if res_d <= TOL * (scale_g + hy_norm) && res_p <= TOL * scale_b {
                return true;
            }
            if !lu_solve(&mut self.jac, n, &mut self.rhs) {
                return false;
            }
            for i in 0..k {
                self.y[i] += self.rhs[i];
            }
            for p in 0..na {
                self.mult[p] += self.rhs[k + p];
            }
        }
        false
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, x| a.max(x.abs()))
}

/// Solves the leading n×n block of `a` against `rhs[..n]` in place (Gaussian elimination with
/// partial pivoting; `a` is overwritten). False when a pivot vanishes (or is not finite).
fn lu_solve(a: &mut DMatrix<f64>, n: usize, rhs: &mut [f64]) -> bool {
    let mut amax = 0.0f64;
    for c in 0..n {
        for r in 0..n {
            amax = amax.max(a[(r, c)].abs());
        }
    }
    for j in 0..n {
        let mut p = j;
        for r in j + 1..n {
            if a[(r, j)].abs() > a[(p, j)].abs() {
                p = r;
            }
        }
        let piv = a[(p, j)];
        if !(piv.abs() > 1e-14 * amax && piv.is_finite()) {
            return false;
        }
        if p != j {
            for c in 0..n {
                let t = a[(j, c)];
                a[(j, c)] = a[(p, c)];
                a[(p, c)] = t;
            }
            rhs.swap(j, p);
        }
        for r in j + 1..n {
            let f = a[(r, j)] / piv;
            if f != 0.0 {
                for c in j + 1..n {
                    a[(r, c)] -= f * a[(j, c)];
                }
                rhs[r] -= f * rhs[j];
            }
        }
    }
    for j in (0..n).rev() {
        let mut v = rhs[j];
        for c in j + 1..n {
            v -= a[(j, c)] * rhs[c];
        }
        rhs[j] = v / a[(j, j)];
    }
    true
}

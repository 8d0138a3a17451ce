//! The program of a [`super::Phase`] with its equalities eliminated.
//!
//! The phase's equality rows E f = b_E (the object wrench G f = w and the contacts' vanishing
//! torques) have full row rank e for every non-degenerate grasp; then every solution is
//! `f = f_p + N y` with f_p the least-norm solution and N (n̄ × (n̄ − e)) an orthonormal basis of
//! null(E), both from a Householder QR with column pivoting of Eᵀ, computed per step (E moves
//! with the object). The phase's objective `½ fᵀ P f + qᵀ f` and inequality rows
//! `A_in f + s = b_in, s ∈ K` become, over y,
//!
//! ```text
//! minimise   ½ yᵀ (Nᵀ P N) y + (Nᵀ (P f_p + q))ᵀ y
//! subject to (A_in N) y + s = b_in − A_in f_p,  s ∈ K      (the same cones, the same rows)
//! ```
//!
//! the same program (the same minimiser f, the same inequality slacks and multipliers), with
//! n̄ − e variables and no zero cone: a much smaller KKT system for clarabel to factor. The
//! equalities' multipliers ν, which the reduced program does not carry, are recovered from the
//! full program's stationarity `P f + q + A_inᵀ z_in + Eᵀ ν = 0` (solvable exactly: the reduced
//! stationarity says its left side lies in range(Eᵀ)), so the KKT residual is the full program's.
//!
//! Everything is preallocated at build; clarabel's solver of the reduced program is set up once
//! with a dense structure (P upper triangle, A column by column), each step overwrites its values.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DMatrixView};

use super::active_set::ActiveSet;
use crate::error::SystemError;

/// A pivot of the QR below this times the first: the equalities count as rank-deficient (the
/// full program is solved instead; f_p and N would lose accuracy to the conditioning).
const RANK_TOL: f64 = 1e-8;

/// The reduction pays while the reduced program stays small: its P and A are dense (every free
/// variable moves the forces of the grasps that carry the equalities' pivots). Measured on the
/// spatial ring (`coop bench distribution --arms M --contact`, load 5–7 on 2 cores): 2 free
/// variables (m = 2), 28 µs a step instead of 76–90 µs; 6 (m = 3), 88–112 µs instead of 166 µs;
/// 10 (m = 4), no gain (about 210 µs either way, a worse p99); 58 (m = 16), about 6 ms instead of
/// under 1 ms. Hence the reduction only up to this many free variables.
const MAX_FREE: usize = 6;

/// A Householder QR with column pivoting of an n×e matrix (n ≥ e), in preallocated storage.
#[derive(Debug)]
struct PivotedQr {
    /// The factored matrix: R on and above the diagonal, the reflectors below (unit head).
    a: DMatrix<f64>,
    /// Reflector scalars: H_j = I − τ_j v_j v_jᵀ.
    tau: Vec<f64>,
    /// perm[j]: the original column in position j.
    perm: Vec<usize>,
    /// Column norms² of the trailing block, for the pivot choice.
    norms: Vec<f64>,
    /// Q = H_0 ⋯ H_{e−1} (n×n).
    q: DMatrix<f64>,
}

impl PivotedQr {
    fn new(n: usize, e: usize) -> PivotedQr {
        PivotedQr {
            a: DMatrix::zeros(n, e),
            tau: vec![0.0; e],
            perm: (0..e).collect(),
            norms: vec![0.0; e],
            q: DMatrix::zeros(n, n),
        }
    }

    /// Factors `self.a` in place and forms Q. Returns false when the matrix is (numerically)
    /// rank-deficient: a pivot below `rank_tol` times the first.
    fn factor(&mut self, rank_tol: f64) -> bool {
        let (n, e) = self.a.shape();
        for (j, p) in self.perm.iter_mut().enumerate() {
            *p = j;
        }
        let mut r00 = 0.0f64;
        for j in 0..e {
            // Pivot: the trailing column of largest norm.
            for c in j..e {
                self.norms[c] = (j..n).map(|r| self.a[(r, c)] * self.a[(r, c)]).sum();
            }
            let mut p = j;
            for c in j + 1..e {
                if self.norms[c] > self.norms[p] {
                    p = c;
                }
            }
            if p != j {
                self.a.swap_columns(j, p);
                self.perm.swap(j, p);
            }
            let norm = self.norms[p].sqrt();
            if j == 0 {
                r00 = norm;
            }
            // Not `norm <= tol`: a NaN counts as rank-deficient.
            if !(norm > rank_tol * r00 && norm > 0.0) {
                return false;
            }
            let alpha = self.a[(j, j)];
            let beta = if alpha >= 0.0 { -norm } else { norm };
            let v0 = alpha - beta;
            self.tau[j] = (beta - alpha) / beta;
            for r in j + 1..n {
                self.a[(r, j)] /= v0;
            }
            self.a[(j, j)] = beta;
            for c in j + 1..e {
                let mut s = self.a[(j, c)];
                for r in j + 1..n {
                    s += self.a[(r, j)] * self.a[(r, c)];
                }
                s *= self.tau[j];
                self.a[(j, c)] -= s;
                for r in j + 1..n {
                    let v = self.a[(r, j)];
                    self.a[(r, c)] -= s * v;
                }
            }
        }
        // Q = H_0 (H_1 ⋯ (H_{e−1} I)).
        self.q.fill_with_identity();
        for j in (0..e).rev() {
            let tau = self.tau[j];
            for c in j..n {
                let mut s = self.q[(j, c)];
                for r in j + 1..n {
                    s += self.a[(r, j)] * self.q[(r, c)];
                }
                s *= tau;
                self.q[(j, c)] -= s;
                for r in j + 1..n {
                    let v = self.a[(r, j)];
                    self.q[(r, c)] -= s * v;
                }
            }
        }
        true
    }
}

/// The reduced program of one phase, and its last solution in the full program's terms.
pub(super) struct Reduced {
    /// Zero-cone rows e of the phase, inequality rows, free variables k = n̄ − e.
    e: usize,
    /// Nonnegative-cone rows of the inequalities (the rest: 3-row second-order cones).
    nonneg: usize,
    rows_in: usize,
    k: usize,
    solver: DefaultSolver<f64>,
    qr: PivotedQr,
    /// The phase's A (rows × n̄) and P (n̄ × n̄, both triangles), dense.
    a: DMatrix<f64>,
    p: DMatrix<f64>,
    /// f_p, and scratch of n̄.
    fp: Vec<f64>,
    g: Vec<f64>,
    /// P N (n̄ × k), Nᵀ P N (k × k), A_in N (rows_in × k).
    pn: DMatrix<f64>,
    pz: DMatrix<f64>,
    az: DMatrix<f64>,
    /// The reduced program's values in clarabel's CSC order.
    pz_val: Vec<f64>,
    az_val: Vec<f64>,
    qz: Vec<f64>,
    bz: Vec<f64>,
    /// The last solve in the full program's terms: x = f, s (0 on the equalities), z (ν first).
    pub(super) x: Vec<f64>,
    pub(super) s: Vec<f64>,
    pub(super) z: Vec<f64>,
    pub(super) status: SolverStatus,
    pub(super) iterations: u32,
    /// The exact shortcut tried before clarabel (`active_set.rs`).
    candidate: Option<ActiveSet>,
    /// The last solve's answer is the verified candidate's (no clarabel iteration ran).
    pub(super) shortcut: bool,
}

/// The reduced program's settings: the full program's, with the gap and feasibility tolerances
/// ten times looser (the reduced-accuracy ones unchanged) and no static regularisation. Its
/// equalities hold by construction, so its residuals measure the inequalities and the
/// stationarity only. Measured on the 10⁴ test instances (the full program's KKT residual,
/// bound violation, wrench error): KKT ≤ 6.8e-9, violation ≤ 1.4e-11, ‖G f − w‖ ≤ 9.8e-12
/// (with the full program's settings: KKT ≤ 3.8e-9); on the m = 2 contact ring 9 iterations
/// a step instead of 10, and each about 15 % cheaper without the regularisation.
fn reduced_settings(full: &DefaultSettings<f64>) -> DefaultSettings<f64> {
    let mut s = full.clone();
    s.tol_gap_abs *= 10.0;
    s.tol_gap_rel *= 10.0;
    s.tol_feas *= 10.0;
    s.tol_ktratio = s.tol_feas.sqrt();
    // Nᵀ P N is positive definite (W is, N has full column rank): the KKT matrix is
    // quasi-definite without the static regularisation, which only perturbs it.
    s.static_regularization_enable = false;
    s
}

/// out = a b (column-major loops, no allocation).
fn mul_into(out: &mut DMatrix<f64>, a: &DMatrixView<f64>, b: &DMatrixView<f64>) {
    out.fill(0.0);
    for c in 0..b.ncols() {
        for j in 0..a.ncols() {
            let bj = b[(j, c)];
            if bj != 0.0 {
                for r in 0..a.nrows() {
                    out[(r, c)] += a[(r, j)] * bj;
                }
            }
        }
    }
}

/// Dense CSC structure of an m×n matrix (every entry stored), or of its upper triangle.
fn dense_csc(m: usize, n: usize, upper: bool) -> CscMatrix<f64> {
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    for c in 0..n {
        let rows = if upper { c + 1 } else { m };
        rowval.extend(0..rows);
        colptr.push(rowval.len());
    }
    let nz = rowval.len();
    CscMatrix::new(m, n, colptr, rowval, vec![1.0; nz])
}

impl Reduced {
    /// The reduced program of a phase with `e` zero-cone rows of `rows` and n̄ = `nbar`
    /// variables, its inequality cones `cones` (the phase's, without the zero cone); None when
    /// nothing is left to reduce (no free variable or no inequality).
    pub(super) fn new(
        nbar: usize,
        e: usize,
        rows: usize,
        cones: &[SupportedConeT<f64>],
        settings: &DefaultSettings<f64>,
        shortcut: bool,
    ) -> Result<Option<Reduced>, SystemError> {
        let rows_in = rows - e;
        if e >= nbar || rows_in == 0 {
            return Ok(None);
        }
        let k = nbar - e;
        if k > MAX_FREE {
            return Ok(None);
        }
        let nonneg = cones
            .iter()
            .map(|c| match c {
                SupportedConeT::NonnegativeConeT(n) => *n,
                _ => 0,
            })
            .sum();
        let pz = dense_csc(k, k, true);
        let az = dense_csc(rows_in, k, false);
        let (qz, bz) = (vec![0.0; k], vec![0.0; rows_in]);
        let solver = DefaultSolver::new(&pz, &qz, &az, &bz, cones, reduced_settings(settings))
            .map_err(|e| SystemError::InvalidOption {
                what: "wrench QP setup (reduced program)",
                message: e.to_string(),
            })?;
        Ok(Some(Reduced {
            e,
            nonneg,
            rows_in,
            k,
            solver,
            qr: PivotedQr::new(nbar, e),
            a: DMatrix::zeros(rows, nbar),
            p: DMatrix::zeros(nbar, nbar),
            fp: vec![0.0; nbar],
            g: vec![0.0; nbar],
            pn: DMatrix::zeros(nbar, k),
            pz: DMatrix::zeros(k, k),
            az: DMatrix::zeros(rows_in, k),
            pz_val: vec![0.0; k * (k + 1) / 2],
            az_val: vec![0.0; rows_in * k],
            qz,
            bz,
            x: vec![0.0; nbar],
            s: vec![0.0; rows],
            z: vec![0.0; rows],
            status: SolverStatus::Unsolved,
            iterations: 0,
            candidate: shortcut.then(|| ActiveSet::new(k, nonneg, rows_in)),
            shortcut: false,
        }))
    }

    /// Solves the phase's program (values: CSC `a_csc` structure with `a_val`, `p_csc` with
    /// `p_val`, `q`, `b`) through the reduced program. Returns false, with nothing solved, when
    /// the equalities are rank-deficient (then the caller solves the full program).
    /// `slack_tol`: how far (absolute) the split's own slacks may leave the cones at a
    /// reduced-accuracy answer (see [`Self::true_slacks_in_cones`]).
    pub(super) fn solve(
        &mut self,
        a_csc: &CscMatrix<f64>,
        p_csc: &CscMatrix<f64>,
        (a_val, p_val, q, b): (&[f64], &[f64], &[f64], &[f64]),
        slack_tol: f64,
    ) -> Result<bool, SystemError> {
        let (e, k, nbar) = (self.e, self.k, self.x.len());
        // Dense A and P (P from its upper triangle).
        self.a.fill(0.0);
        for c in 0..nbar {
            for j in a_csc.colptr[c]..a_csc.colptr[c + 1] {
                self.a[(a_csc.rowval[j], c)] = a_val[j];
            }
        }
        self.p.fill(0.0);
        for c in 0..nbar {
            for j in p_csc.colptr[c]..p_csc.colptr[c + 1] {
                let r = p_csc.rowval[j];
                self.p[(r, c)] = p_val[j];
                self.p[(c, r)] = p_val[j];
            }
        }
        // Eᵀ Π = Q R.
        for r in 0..e {
            for c in 0..nbar {
                self.qr.a[(c, r)] = self.a[(r, c)];
            }
        }
        if !self.qr.factor(RANK_TOL) {
            return Ok(false);
        }
        // f_p = Q₁ y, R₁₁ᵀ y = Πᵀ b_E (forward substitution).
        let (qr, g) = (&self.qr, &mut self.g);
        for j in 0..e {
            let mut v = b[qr.perm[j]];
            for i in 0..j {
                v -= qr.a[(i, j)] * g[i];
            }
            g[j] = v / qr.a[(j, j)];
        }
        for r in 0..nbar {
            self.fp[r] = (0..e).map(|j| qr.q[(r, j)] * g[j]).sum();
        }
        let n = qr.q.columns(e, k);
        // Nᵀ P N (upper triangle, column by column), Nᵀ (P f_p + q).
        // Plain loops: nalgebra's gemm hands larger products to matrixmultiply, which
        // allocates its packing buffers.
        mul_into(&mut self.pn, &self.p.as_view(), &n);
        for c in 0..k {
            for r in 0..k {
                self.pz[(r, c)] = (0..nbar).map(|j| n[(j, r)] * self.pn[(j, c)]).sum();
            }
        }
        let mut slot = 0;
        for c in 0..k {
            for r in 0..=c {
                // Symmetrised: rounding leaves Nᵀ P N a hair off symmetric.
                self.pz_val[slot] = 0.5 * (self.pz[(r, c)] + self.pz[(c, r)]);
                slot += 1;
            }
        }
        for r in 0..nbar {
            self.g[r] = q[r] + (0..nbar).map(|c| self.p[(r, c)] * self.fp[c]).sum::<f64>();
        }
        for c in 0..k {
            self.qz[c] = (0..nbar).map(|r| n[(r, c)] * self.g[r]).sum();
        }
        // A_in N, b_in − A_in f_p.
        let a_in = self.a.rows(e, self.rows_in);
        mul_into(&mut self.az, &a_in, &n);
        for r in 0..self.rows_in {
            let af: f64 = (0..nbar).map(|c| a_in[(r, c)] * self.fp[c]).sum();
            self.bz[r] = b[e + r] - af;
        }
        self.shortcut = match &mut self.candidate {
            Some(c) => c.solve(&self.pz, &self.qz, &self.az, &self.bz),
            None => false,
        };
        if self.shortcut {
            self.read(q, b, slack_tol);
            return Ok(true);
        }
        let err = |err: clarabel::solver::DataUpdateError| SystemError::InvalidOption {
            what: "wrench QP data update (reduced program)",
            message: err.to_string(),
        };
        self.solver.update_P(&self.pz_val).map_err(err)?;
        self.az_val.copy_from_slice(self.az.as_slice());
        self.solver.update_A(&self.az_val).map_err(err)?;
        self.solver.update_q(&self.qz).map_err(err)?;
        self.solver.update_b(&self.bz).map_err(err)?;
        self.solver.solve();
        self.read(q, b, slack_tol);
        Ok(true)
    }

    /// At a reduced-accuracy answer (clarabel's `AlmostSolved`: its primal residual stalls near
    /// 1e-10 on some grasps): whether the split's own slacks `b_in − A_in f` lie within `tol` of
    /// the cones (the right-hand sides are tightened by the feasibility margin, `tol` is half
    /// of it: the raw bounds then hold with the other half); they replace the solver's s.
    fn true_slacks_in_cones(&mut self, b: &[f64], tol: f64) -> bool {
        let (e, nbar) = (self.e, self.x.len());
        let a_in = self.a.rows(e, self.rows_in);
        for r in 0..self.rows_in {
            let af: f64 = (0..nbar).map(|c| a_in[(r, c)] * self.x[c]).sum();
            self.s[e + r] = b[e + r] - af;
        }
        let s = &self.s[e..];
        // Not `s < 0`: a NaN fails.
        if !s[..self.nonneg].iter().all(|v| *v >= -tol) {
            return false;
        }
        s[self.nonneg..]
            .chunks_exact(3)
            .all(|c| c[0] + tol >= (c[1] * c[1] + c[2] * c[2]).sqrt())
    }

    /// The reduced solution in the full program's terms: f = f_p + N y, the inequalities' s and
    /// z as solved, ν from the full stationarity (R₁₁ Πᵀ ν = −Q₁ᵀ (P f + q + A_inᵀ z_in)).
    fn read(&mut self, q: &[f64], b: &[f64], slack_tol: f64) {
        let (e, k, nbar) = (self.e, self.k, self.x.len());
        let sol = &self.solver.solution;
        let (y, s, z): (&[f64], &[f64], &[f64]) =
            if let (true, Some(c)) = (self.shortcut, &self.candidate) {
                self.status = SolverStatus::Solved;
                self.iterations = 0;
                (&c.y, &c.s, &c.z)
            } else {
                self.status = sol.status;
                self.iterations = sol.iterations;
                (&sol.x, &sol.s, &sol.z)
            };
        let qm = &self.qr.q;
        for r in 0..nbar {
            self.x[r] = self.fp[r] + (0..k).map(|c| qm[(r, e + c)] * y[c]).sum::<f64>();
        }
        self.s[..e].fill(0.0);
        self.s[e..].copy_from_slice(s);
        self.z[e..].copy_from_slice(z);
        if self.status == SolverStatus::AlmostSolved && !self.true_slacks_in_cones(b, slack_tol) {
            // Reduced accuracy and the split leaves a (tightened) cone: not accepted.
            self.status = SolverStatus::InsufficientProgress;
        }
        let qm = &self.qr.q;
        let a_in = self.a.rows(e, self.rows_in);
        for c in 0..nbar {
            let px: f64 = (0..nbar).map(|j| self.p[(c, j)] * self.x[j]).sum();
            let atz: f64 = (0..self.rows_in)
                .map(|r| a_in[(r, c)] * self.z[e + r])
                .sum();
            self.g[c] = px + q[c] + atz;
        }
        // t = −Q₁ᵀ g, then R₁₁ u = t (back substitution), ν[perm[j]] = u[j].
        let qr = &self.qr;
        for j in (0..e).rev() {
            let mut v: f64 = -(0..nbar).map(|r| qm[(r, j)] * self.g[r]).sum::<f64>();
            for i in j + 1..e {
                v -= qr.a[(j, i)] * self.z[qr.perm[i]];
            }
            self.z[qr.perm[j]] = v / qr.a[(j, j)];
        }
    }
}

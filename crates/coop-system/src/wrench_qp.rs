//! Wrench distribution as a per-step conic program (second-order cones, exact friction cones).
//!
//! Over the stacked grasp wrenches f (n̄ = Σ t_i, each grasp's coordinates force first, then
//! torque, world axes, about the grasp point), solve
//!
//! ```text
//! minimise   ½ (f − f_ref)ᵀ W (f − f_ref)
//! subject to G f = w                                                  (the object wrench)
//!            contact grasps:  ‖f_t‖ ≤ μ f_n          (spatial: a second-order cone; planar: the
//!                                                      two faces of the 2-D cone, which is exact)
//!                             f_min ≤ f_n ≤ f_max
//!                             soft finger: |τ_n| ≤ μ_t f_n, tangential torques 0
//!                             hard finger: every torque coordinate 0
//!            torque bounds:   τ_min ≤ J_iᵀ f_i + b_i ≤ τ_max (per joint, finite bounds only)
//! ```
//!
//! with `G` the d×n̄ map from grasp wrenches to the object wrench (the transpose of coop's
//! G_grasp) and `W` block-diagonal per grasp (symmetric positive definite blocks). When the
//! bounds and cones do not admit G f = w (clarabel reports the program primal infeasible), a
//! second program with a free slack e in the equality, `G f + e = w`, and `½ ρ ‖e‖²` of large
//! weight added to the objective, returns the feasible split whose wrench is nearest to w (least
//! squares), and [`WrenchQpSolution::infeasible`] is set. Every inequality and cone is tightened by
//! a relative margin of 1e-9 ([`WrenchQpSettings::feasibility_margin`]) so that the solver's finite
//! accuracy cannot leave a bound violated.
//!
//! The program's variables are only the coordinates a grasp can transmit (`ColumnMap`): a hard
//! finger's torque coordinates are zero and get no variable, a soft finger's torque is `n τ_n`
//! with one variable τ_n / μ_t (of the forces' magnitude), so no zero-cone row pins a coordinate
//! to zero; f = S x after the solve (S fixed in structure, its values the step's normals). At
//! m = 16 spatial soft fingers that is 64 variables instead of 96 and 32 fewer rows.
//!
//! clarabel's Ruiz equilibration is off: with it, some well-scaled instances stall (the
//! duality gap oscillating until the iteration limit); without it, all 10⁴ test instances solve.
//!
//! A step first solves the program without the torque-bound rows (the relaxed program: a smaller
//! KKT system; without contacts it has no inequality at all and clarabel solves it at its start
//! point). When that split keeps every finite torque bound, tightened by the margin the full
//! program would use, it is the full program's split (the same strictly convex objective, and its
//! minimiser over the larger set lies in the smaller one) and the step ends; otherwise the full
//! program is solved, then the slacked one if that is infeasible
//! ([`WrenchQpSolution::programs`] says how many ran).
//!
//! The relaxed and the exact program are solved with their equalities eliminated
//! (`f = f_p + N y`, N an orthonormal basis of the equalities' null space, per step) when that
//! leaves few free variables (see `wrench_qp/reduced.rs`: the same program over y, with no
//! zero cone and a far smaller KKT system); the full program is solved instead when the
//! equalities are rank-deficient, or after the reduced one when that does not settle. The
//! reduced program is first tried without clarabel: an exact active-set candidate, kept only when
//! it satisfies the program's KKT conditions (`wrench_qp/active_set.rs`,
//! [`WrenchQpSettings::shortcut`]).
//!
//! The problem's sparsity is fixed by [`WrenchQpSpec`] when the structure is built
//! ([`WrenchQp::new`]), which also sets clarabel's solvers of the relaxed and the exact program up
//! (the slacked program's at its first solve, from that step's values: it equilibrates);
//! each later step only overwrites values ([`WrenchQpData`]) and solves again through clarabel's
//! data-update interface, so the KKT system's symbolic factorisation and every buffer are reused.
//! An interior-point method cannot be warm-started from the previous step's solution (clarabel
//! offers no such interface; its issue #206). clarabel's `solve` still allocates one block of
//! about 400 bytes per call that iterates (the map of its iterations' timers); the
//! counting-allocator test (`tests/no_alloc.rs`, `wrench_qp_allocations_per_solve`) allows at
//! most one per clarabel solve ([`WrenchQpSolution::solves`]). Deterministic: single-threaded,
//! no randomness; a repeated solve of the same values gives the same split bit for bit.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector, Vector3};

use crate::error::SystemError;

mod active_set;
mod reduced;
use reduced::Reduced;

/// The cone of one grasp.
#[derive(Debug, Clone, PartialEq)]
pub enum GraspCone {
    /// A bilateral (rigid or point) grasp: its wrench is unconstrained.
    Bilateral,
    /// A unilateral contact with Coulomb friction.
    Contact(ContactCone),
}

/// Friction cone and normal-force bounds of a contact grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactCone {
    /// Coulomb friction coefficient μ (> 0): ‖f_t‖ ≤ μ f_n.
    pub mu: f64,
    /// Torsional friction coefficient μ_t (m) of a soft finger (spatial grasps with torque
    /// coordinates only): |τ_n| ≤ μ_t f_n, tangential torques zero. `None`: a hard finger, every
    /// torque coordinate of the grasp is zero.
    pub torsional_mu: Option<f64>,
    /// Least normal force f_min (≥ 0, N).
    pub f_min: f64,
    /// Largest normal force f_max (> f_min; `f64::INFINITY` = none).
    pub f_max: f64,
}

/// One grasp of the problem.
#[derive(Debug, Clone, PartialEq)]
pub struct QpGrasp {
    /// Force coordinates (2 planar, 3 spatial).
    pub force_dim: usize,
    /// Torque coordinates after the force (0 point grasp, 1 planar rigid, 3 spatial rigid).
    pub torque_dim: usize,
    /// Friction cone, or none.
    pub cone: GraspCone,
    /// Lower joint-torque bounds of the arm holding it (one per joint; `-∞` = none).
    pub tau_min: Vec<f64>,
    /// Upper joint-torque bounds (one per joint; `+∞` = none).
    pub tau_max: Vec<f64>,
}

impl QpGrasp {
    /// Task dimension t = force_dim + torque_dim.
    pub fn dim(&self) -> usize {
        self.force_dim + self.torque_dim
    }
    /// Joint count of the arm (the length of the torque bounds).
    pub fn joints(&self) -> usize {
        self.tau_min.len()
    }
}

/// Solver settings.
#[derive(Debug, Clone, PartialEq)]
pub struct WrenchQpSettings {
    /// Weight ρ of the wrench slack of the fallback program, relative to the largest entry of W.
    /// The fallback's wrench error exceeds the least attainable by about ‖W (f − f_ref)‖ / ρ;
    /// much larger weights make clarabel misreport wrenches far out of reach as infeasible.
    /// Default 1e2.
    pub slack_weight: f64,
    /// clarabel's gap and feasibility tolerances. Default 1e-10.
    pub tolerance: f64,
    /// Iteration limit. Default 100.
    pub max_iter: u32,
    /// A step whose exact program is solved is still flagged infeasible when ‖G f − w‖∞ exceeds
    /// this times `1 + ‖w‖∞`. Default 1e-7.
    pub infeasible_slack: f64,
    /// A constraint counts as active when its slack is below this times its scale. Default 1e-6.
    pub active_tolerance: f64,
    /// Every inequality and cone is tightened by this times `1 + ‖b‖∞ + ‖w‖∞` (b: the
    /// inequalities' right-hand sides), so that the solver's finite primal accuracy cannot put
    /// the split outside a bound. Default 1e-9.
    pub feasibility_margin: f64,
    /// Before clarabel, try the reduced program's exact active-set candidate and keep it when it
    /// satisfies the program's KKT conditions (`wrench_qp/active_set.rs`). Default true; false:
    /// clarabel solves every step (the comparison in the tests).
    pub shortcut: bool,
}

impl Default for WrenchQpSettings {
    fn default() -> Self {
        WrenchQpSettings {
            slack_weight: 1e2,
            tolerance: 1e-11,
            max_iter: 100,
            infeasible_slack: 1e-7,
            active_tolerance: 1e-6,
            feasibility_margin: 1e-9,
            shortcut: true,
        }
    }
}

/// The fixed structure of a problem: object dimension d and the grasps, in stacking order.
#[derive(Debug, Clone, PartialEq)]
pub struct WrenchQpSpec {
    /// Object wrench dimension d (3 planar, 6 spatial).
    pub dim: usize,
    /// The grasps.
    pub grasps: Vec<QpGrasp>,
    /// Settings.
    pub settings: WrenchQpSettings,
}

/// Per-step values, preallocated by [`WrenchQp::new`]; the caller overwrites them before
/// [`WrenchQp::solve`].
#[derive(Debug, Clone)]
pub struct WrenchQpData {
    /// G (d×n̄): the object wrench of the grasp wrenches, `w = G f`.
    pub grasp_map: DMatrix<f64>,
    /// The object wrench w to deliver (d).
    pub wrench: DVector<f64>,
    /// Objective reference f_ref (n̄).
    pub reference: DVector<f64>,
    /// Objective weight blocks W_i (t_i×t_i, symmetric positive definite; the upper triangle is
    /// read).
    pub weights: Vec<DMatrix<f64>>,
    /// Contact normal per grasp (world axes, unit, pointing from the finger into the object: the
    /// direction of a pushing force; planar grasps use x, y). Ignored for bilateral grasps.
    pub normals: Vec<Vector3<f64>>,
    /// Torque map per grasp, J_i (t_i×n_i): the joint torques are `τ_i = J_iᵀ f_i + b_i`.
    pub torque_jacobians: Vec<DMatrix<f64>>,
    /// Torque offset per grasp, b_i (n_i).
    pub torque_offsets: Vec<DVector<f64>>,
}

/// Result of the last [`WrenchQp::solve`].
#[derive(Debug, Clone)]
pub struct WrenchQpSolution {
    /// Grasp wrenches f (n̄). When the bounds and cones alone admit no split (e.g. the torque
    /// offsets b exceed a torque bound whatever f), the solver cannot return one: `status` is not
    /// `Solved`, `infeasible` is set and `forces` is the reference f_ref.
    pub forces: DVector<f64>,
    /// G f − w (d): zero (to the solver's accuracy) unless infeasible.
    pub wrench_error: DVector<f64>,
    /// ‖G f − w‖∞ exceeded the settings' threshold: the constraints do not admit the wrench.
    pub infeasible: bool,
    /// clarabel's status.
    pub status: SolverStatus,
    /// Interior-point iterations (of every program the solve ran).
    pub iterations: u32,
    /// Programs the solve ran (1 to 3: the relaxed one, the exact one, the slacked one).
    pub programs: u32,
    /// clarabel solves the step ran: `programs`, plus one for each of the first two programs
    /// whose reduced form ran and fell through to the full one (clarabel allocates once per
    /// solve).
    pub solves: u32,
    /// The split is the reduced program's verified active-set candidate (see
    /// `wrench_qp/active_set.rs`): no interior-point iteration ran for the program that gave it.
    pub shortcut: bool,
    /// Per grasp: its friction cone (or a normal-force bound) binds.
    pub cone_active: Vec<bool>,
    /// Per joint (flat, arm by arm): its lower or upper torque bound binds.
    pub torque_active: Vec<bool>,
}

/// What a row of the constraint matrix is, for the active-set report.
#[derive(Debug, Clone, Copy, PartialEq)]
enum RowTag {
    Equality,
    Cone(usize),
    Torque(usize),
}

/// One of the two programs a step may solve: without the wrench slack (the step's program,
/// G f = w exactly) or with it (the fallback when that one is infeasible).
struct Phase {
    slack: bool,
    /// With the torque-bound rows (false: the relaxed program, see [`WrenchQp::solve`]).
    torques: bool,
    /// Built at its first solve, from that step's values (its equilibration then fits the
    /// problem's magnitudes); later solves update its data.
    solver: Option<DefaultSolver<f64>>,
    cones: Vec<SupportedConeT<f64>>,
    rows: usize,
    /// CSC slot of each generated entry of A / P, in generation order.
    a_slot: Vec<usize>,
    p_slot: Vec<usize>,
    a_gen: Vec<f64>,
    a_val: Vec<f64>,
    p_gen: Vec<f64>,
    p_val: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    /// b before the feasibility margin.
    b_raw: Vec<f64>,
    tags: Vec<RowTag>,
    /// Zero-cone rows, then nonnegative rows, then 3-row second-order cones.
    zero_rows: usize,
    nonneg_rows: usize,
    /// The structure (values: those of the first solve), for the setup and the KKT residual.
    a_csc: CscMatrix<f64>,
    p_csc: CscMatrix<f64>,
    /// The same program with its equalities eliminated (see `reduced.rs`), when it has
    /// inequalities and free variables left; solved instead of the full one unless the
    /// equalities are rank-deficient or it fails.
    reduced: Option<Reduced>,
    /// The last solve's answer is the reduced program's.
    used_reduced: bool,
    /// −W f_ref over the coordinates of f (n̄), before Sᵀ.
    q_full: Vec<f64>,
    /// The last solve's split over the coordinates of f, S x (n̄).
    f: Vec<f64>,
    /// Iterations of a reduced solve that failed before the full one ran.
    spent: u32,
    /// A reduced solve ran before the full one (two clarabel solves for this program).
    fell_through: bool,
}

/// The conic program of [`WrenchQpSpec`] with its clarabel solvers, set up once.
pub struct WrenchQp {
    spec: WrenchQpSpec,
    /// Per-step values to fill.
    pub data: WrenchQpData,
    solution: WrenchQpSolution,
    settings: DefaultSettings<f64>,
    offsets: Vec<usize>,
    /// The program's variables (`ColumnMap`).
    map: ColumnMap,
    nbar: usize,
    exact: Phase,
    slacked: Phase,
    /// The exact program without the torque-bound rows, when there are any (see [`Self::solve`]).
    relaxed: Option<Phase>,
    /// The program of the last solve's split.
    last: Last,
}

/// Which program gave the last split.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Last {
    Relaxed,
    Exact,
    Slacked,
}

impl std::fmt::Debug for WrenchQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WrenchQp")
            .field("spec", &self.spec)
            .field("rows", &self.exact.rows)
            .finish_non_exhaustive()
    }
}

/// A tangent basis (t1, t2) of a unit normal: t1 ⟂ the normal's smallest-magnitude axis.
fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let k = (0..3)
        .min_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs()))
        .unwrap_or(0);
    let mut e = Vector3::zeros();
    e[k] = 1.0;
    let t1 = e.cross(n);
    let t1 = t1 / t1.norm().max(f64::MIN_POSITIVE);
    (t1, n.cross(&t1))
}

/// Receives the generated entries of A and b, row by row.
trait Sink {
    /// Starts a new row of kind `tag` with right-hand side `b`; returns its index.
    fn row(&mut self, tag: RowTag, b: f64) -> usize;
    /// Entry (current row, column) = v.
    fn entry(&mut self, col: usize, v: f64);
}

/// Records the structure (setup).
#[derive(Default)]
struct Pattern {
    rows: usize,
    cur: usize,
    tags: Vec<RowTag>,
    b: Vec<f64>,
    ij: Vec<(usize, usize)>,
    v: Vec<f64>,
}

impl Sink for Pattern {
    fn row(&mut self, tag: RowTag, b: f64) -> usize {
        self.cur = self.rows;
        self.rows += 1;
        self.tags.push(tag);
        self.b.push(b);
        self.cur
    }
    fn entry(&mut self, col: usize, v: f64) {
        self.ij.push((self.cur, col));
        self.v.push(v);
    }
}

/// Writes values in generation order (each step).
struct Values<'a> {
    k: usize,
    r: usize,
    gen: &'a mut [f64],
    b: &'a mut [f64],
}

impl Sink for Values<'_> {
    fn row(&mut self, _tag: RowTag, b: f64) -> usize {
        self.b[self.r] = b;
        self.r += 1;
        self.r - 1
    }
    fn entry(&mut self, _col: usize, v: f64) {
        self.gen[self.k] = v;
        self.k += 1;
    }
}

/// The program's variables x: only the coordinates a grasp can transmit. A hard finger's torque
/// coordinates are zero (no variable); a soft finger's torque is `n τ_n` (one variable, the
/// normal torque τ_n); every other coordinate is its own variable; the slack (if any) follows.
/// So f = S x with S fixed in structure (per spec) and in value by the normals (per step).
#[derive(Debug, Clone)]
struct ColumnMap {
    /// Per coordinate of [f; e]: its program column, or `None` (always zero).
    col: Vec<Option<usize>>,
    /// Per coordinate: `Some((grasp, k, μ_t))` when its coefficient is μ_t times the grasp's
    /// normal's k-th component (a soft finger's torque: its variable is τ_n / μ_t, of the
    /// forces' magnitude), `None` when it is 1.
    normal: Vec<Option<(usize, usize, f64)>>,
    /// Program variables without the slack.
    vars: usize,
}

impl ColumnMap {
    fn new(spec: &WrenchQpSpec) -> ColumnMap {
        let (mut col, mut normal, mut next) = (Vec::new(), Vec::new(), 0);
        for (i, g) in spec.grasps.iter().enumerate() {
            for _ in 0..g.force_dim {
                col.push(Some(next));
                normal.push(None);
                next += 1;
            }
            let torsional = match &g.cone {
                GraspCone::Contact(c) => Some(c.torsional_mu.filter(|_| g.torque_dim == 3)),
                GraspCone::Bilateral => None,
            };
            match torsional {
                None => {
                    for _ in 0..g.torque_dim {
                        col.push(Some(next));
                        normal.push(None);
                        next += 1;
                    }
                }
                Some(Some(mt)) => {
                    for k in 0..3 {
                        col.push(Some(next));
                        normal.push(Some((i, k, mt)));
                    }
                    next += 1;
                }
                Some(None) => {
                    for _ in 0..g.torque_dim {
                        col.push(None);
                        normal.push(None);
                    }
                }
            }
        }
        for k in 0..spec.dim {
            col.push(Some(next + k));
            normal.push(None);
        }
        ColumnMap {
            col,
            normal,
            vars: next,
        }
    }

    /// Coordinate `c`'s program column and coefficient (S's entry), or `None`.
    fn at(&self, data: &WrenchQpData, c: usize) -> Option<(usize, f64)> {
        let col = self.col[c]?;
        Some(match self.normal[c] {
            Some((i, k, mt)) => (col, mt * data.normals[i][k]),
            None => (col, 1.0),
        })
    }

    /// f = S x (the first n̄ coordinates), into `f`.
    fn expand(&self, data: &WrenchQpData, x: &[f64], f: &mut [f64]) {
        for (c, fc) in f.iter_mut().enumerate() {
            *fc = self.at(data, c).map_or(0.0, |(col, k)| k * x[col]);
        }
    }
}

/// A sink over the coordinates of [f; e] that writes the program's columns (`ColumnMap`).
struct Mapped<'a, S: Sink> {
    map: &'a ColumnMap,
    data: &'a WrenchQpData,
    sink: &'a mut S,
}

impl<S: Sink> Sink for Mapped<'_, S> {
    fn row(&mut self, tag: RowTag, b: f64) -> usize {
        self.sink.row(tag, b)
    }
    fn entry(&mut self, c: usize, v: f64) {
        if let Some((col, k)) = self.map.at(self.data, c) {
            self.sink.entry(col, k * v);
        }
    }
}

/// Row `v · f_grasp` (columns `c0 + k`) with a scale `s`, over the first `len` coordinates.
fn dot_row<S: Sink>(sink: &mut S, c0: usize, v: &[f64], s: f64) {
    for (k, x) in v.iter().enumerate() {
        sink.entry(c0 + k, s * x);
    }
}

/// Generates every row of A and b: equalities (zero cone), then the linear inequalities
/// (nonnegative cone), then the 3-row second-order cones, in a fixed order.
fn generate<S: Sink>(
    spec: &WrenchQpSpec,
    data: &WrenchQpData,
    (offs, map): (&[usize], &ColumnMap),
    (slack, torques): (bool, bool),
    sink: &mut S,
) {
    let sink = &mut Mapped { map, data, sink };
    let d = spec.dim;
    let nbar = offs[spec.grasps.len()];
    // G f (+ e⁺ − e⁻) = w
    for r in 0..d {
        sink.row(RowTag::Equality, data.wrench[r]);
        for c in 0..nbar {
            sink.entry(c, data.grasp_map[(r, c)]);
        }
        if slack {
            sink.entry(nbar + r, 1.0);
        }
    }
    // The contact torques that must vanish (hard finger: all; soft finger: the tangential two)
    // have no program variable (`ColumnMap`): no rows.
    linear_inequalities(spec, data, offs, torques, sink);
    // Spatial friction cones: s = [μ nᵀ f; t1ᵀ f; t2ᵀ f] ∈ SOC(3).
    for (i, g) in spec.grasps.iter().enumerate() {
        let GraspCone::Contact(c) = &g.cone else {
            continue;
        };
        if g.force_dim != 3 {
            continue;
        }
        let n = data.normals[i];
        let (t1, t2) = tangents(&n);
        sink.row(RowTag::Cone(i), 0.0);
        dot_row(sink, offs[i], n.as_slice(), -c.mu);
        for t in [t1, t2] {
            sink.row(RowTag::Cone(i), 0.0);
            dot_row(sink, offs[i], t.as_slice(), -1.0);
        }
    }
}

/// The nonnegative-cone rows after the slacks: normal-force bounds, planar friction faces,
/// torsional friction, torque bounds.
fn linear_inequalities<S: Sink>(
    spec: &WrenchQpSpec,
    data: &WrenchQpData,
    offs: &[usize],
    torques: bool,
    sink: &mut S,
) {
    let mut joint = 0;
    for (i, g) in spec.grasps.iter().enumerate() {
        let c0 = offs[i];
        if let GraspCone::Contact(c) = &g.cone {
            let n = data.normals[i];
            let nf = &n.as_slice()[..g.force_dim];
            // f_n ≥ f_min: s = nᵀ f − f_min
            sink.row(RowTag::Cone(i), -c.f_min);
            dot_row(sink, c0, nf, -1.0);
            if c.f_max.is_finite() {
                sink.row(RowTag::Cone(i), c.f_max);
                dot_row(sink, c0, nf, 1.0);
            }
            if g.force_dim == 2 {
                // |tᵀ f| ≤ μ nᵀ f with t = n rotated by +90°: s = (μ n ∓ t)ᵀ f
                let t = [-n.y, n.x];
                for sgn in [-1.0, 1.0] {
                    sink.row(RowTag::Cone(i), 0.0);
                    sink.entry(c0, -(c.mu * n.x + sgn * t[0]));
                    sink.entry(c0 + 1, -(c.mu * n.y + sgn * t[1]));
                }
            }
            if let (Some(mt), 3) = (c.torsional_mu, g.torque_dim) {
                // |nᵀ τ| ≤ μ_t nᵀ f
                for sgn in [-1.0, 1.0] {
                    sink.row(RowTag::Cone(i), 0.0);
                    dot_row(sink, c0, n.as_slice(), -mt);
                    dot_row(sink, c0 + 3, n.as_slice(), sgn);
                }
            }
        }
        let (jac, off) = (&data.torque_jacobians[i], &data.torque_offsets[i]);
        for j in (0..g.joints()).filter(|_| torques) {
            let col = jac.column(j);
            if g.tau_max[j].is_finite() {
                // s = τ_max − b − Jᵀ f
                sink.row(RowTag::Torque(joint + j), g.tau_max[j] - off[j]);
                dot_row(sink, c0, col.as_slice(), 1.0);
            }
            if g.tau_min[j].is_finite() {
                // s = Jᵀ f + b − τ_min
                sink.row(RowTag::Torque(joint + j), off[j] - g.tau_min[j]);
                dot_row(sink, c0, col.as_slice(), -1.0);
            }
        }
        joint += g.joints();
    }
}

/// Generates the upper triangle of the program's P = Sᵀ blockdiag(W_i (, ρ I_d)) S
/// (`ColumnMap`) in a fixed order; entries of one program position may repeat (summed).
fn generate_p(
    spec: &WrenchQpSpec,
    data: &WrenchQpData,
    (offs, map): (&[usize], &ColumnMap),
    rho: Option<f64>,
    out: &mut dyn FnMut(usize, usize, f64),
) {
    for (i, g) in spec.grasps.iter().enumerate() {
        let w = &data.weights[i];
        for c in 0..g.dim() {
            let Some((cc, kc)) = map.at(data, offs[i] + c) else {
                continue;
            };
            for r in 0..=c {
                let Some((cr, kr)) = map.at(data, offs[i] + r) else {
                    continue;
                };
                // Both (r, c) and (c, r) of W land on the diagonal when they share a column.
                let twice = if r != c && cr == cc { 2.0 } else { 1.0 };
                out(cr, cc, twice * kr * kc * w[(r, c)]);
            }
        }
    }
    if let Some(rho) = rho {
        for k in 0..spec.dim {
            out(map.vars + k, map.vars + k, rho);
        }
    }
}

/// CSC matrix of the entries `ij` (row, col) with values `v`, and each entry's CSC slot;
/// entries at the same position share one slot (their values summed).
fn to_csc(m: usize, n: usize, ij: &[(usize, usize)], v: &[f64]) -> (CscMatrix<f64>, Vec<usize>) {
    let mut order: Vec<usize> = (0..ij.len()).collect();
    order.sort_by_key(|&k| (ij[k].1, ij[k].0));
    let mut colptr = vec![0usize; n + 1];
    let mut slot = vec![0usize; ij.len()];
    let mut rowval: Vec<usize> = Vec::with_capacity(ij.len());
    let mut nzval: Vec<f64> = Vec::with_capacity(ij.len());
    let mut last = None;
    for &k in &order {
        if last == Some(ij[k]) {
            *nzval.last_mut().unwrap_or(&mut 0.0) += v[k];
        } else {
            rowval.push(ij[k].0);
            nzval.push(v[k]);
            colptr[ij[k].1 + 1] += 1;
            last = Some(ij[k]);
        }
        slot[k] = rowval.len() - 1;
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    (CscMatrix::new(m, n, colptr, rowval, nzval), slot)
}

/// `val` = the sum of the generated values `gen` at each CSC slot.
fn scatter(slots: &[usize], gen: &[f64], val: &mut [f64]) {
    val.iter_mut().for_each(|v| *v = 0.0);
    for (&s, g) in slots.iter().zip(gen) {
        val[s] += g;
    }
}

fn bad(what: &'static str, message: String) -> SystemError {
    SystemError::InvalidOption { what, message }
}

/// Checks a spec: dimensions, friction coefficients, bounds.
fn check_spec(spec: &WrenchQpSpec) -> Result<(), SystemError> {
    if !matches!(spec.dim, 3 | 6) {
        return Err(bad(
            "wrench QP object dimension",
            format!("{} (expected 3 or 6)", spec.dim),
        ));
    }
    if spec.grasps.is_empty() {
        return Err(bad("wrench QP grasps", "none".into()));
    }
    for (i, g) in spec.grasps.iter().enumerate() {
        let ok = matches!(
            (g.force_dim, g.torque_dim),
            (2, 0) | (2, 1) | (3, 0) | (3, 3)
        );
        if !ok {
            return Err(bad(
                "wrench QP grasp layout",
                format!(
                    "grasp {i}: {} force + {} torque coordinates",
                    g.force_dim, g.torque_dim
                ),
            ));
        }
        if g.tau_min.len() != g.tau_max.len() {
            return Err(bad(
                "wrench QP torque bounds",
                format!("grasp {i}: τ_min and τ_max lengths differ"),
            ));
        }
        for (j, (lo, hi)) in g.tau_min.iter().zip(&g.tau_max).enumerate() {
            if lo.is_nan() || hi.is_nan() || lo >= hi {
                return Err(bad(
                    "wrench QP torque bounds",
                    format!("grasp {i} joint {j}: need τ_min < τ_max, got {lo} and {hi}"),
                ));
            }
        }
        if let GraspCone::Contact(c) = &g.cone {
            let fine = c.mu.is_finite() && c.mu > 0.0;
            if !fine {
                return Err(bad(
                    "friction coefficient mu",
                    format!("grasp {i}: {} (need > 0)", c.mu),
                ));
            }
            if !(c.f_min.is_finite() && c.f_min >= 0.0 && c.f_max > c.f_min) {
                return Err(bad(
                    "normal-force bounds",
                    format!(
                        "grasp {i}: need 0 ≤ f_min < f_max, got {} and {}",
                        c.f_min, c.f_max
                    ),
                ));
            }
            match (c.torsional_mu, g.torque_dim) {
                (Some(mt), 3) if mt.is_finite() && mt > 0.0 => {}
                (Some(mt), 3) => {
                    return Err(bad(
                        "torsional friction mu_t",
                        format!("grasp {i}: {mt} (need > 0)"),
                    ))
                }
                (Some(_), t) => {
                    return Err(bad(
                        "torsional friction mu_t",
                        format!(
                        "grasp {i}: a soft finger needs 3 torque coordinates, the grasp has {t}"
                    ),
                    ))
                }
                (None, _) => {}
            }
        }
    }
    Ok(())
}

impl Phase {
    fn new(
        spec: &WrenchQpSpec,
        data: &WrenchQpData,
        layout: (&[usize], &ColumnMap),
        (slack, torques): (bool, bool),
    ) -> Phase {
        let d = spec.dim;
        let nbar = layout.0[spec.grasps.len()];
        let mut pat = Pattern::default();
        generate(spec, data, layout, (slack, torques), &mut pat);
        let nvar = layout.1.vars + if slack { d } else { 0 };
        // Structural values: every entry stored (values 1 so that nothing is dropped).
        let ones = vec![1.0; pat.ij.len()];
        let (a_csc, a_slot) = to_csc(pat.rows, nvar, &pat.ij, &ones);
        let mut pij = Vec::new();
        let rho = slack.then_some(1.0);
        generate_p(spec, data, layout, rho, &mut |r, c, _| pij.push((r, c)));
        let (p_csc, p_slot) = to_csc(nvar, nvar, &pij, &vec![1.0; pij.len()]);
        let zero_rows = d;
        let soc = spec
            .grasps
            .iter()
            .filter(|g| matches!(g.cone, GraspCone::Contact(_)) && g.force_dim == 3)
            .count();
        let nonneg_rows = pat.rows - zero_rows - 3 * soc;
        let mut cones = vec![
            SupportedConeT::ZeroConeT(zero_rows),
            SupportedConeT::NonnegativeConeT(nonneg_rows),
        ];
        cones.extend((0..soc).map(|_| SupportedConeT::SecondOrderConeT(3)));
        let (na, np) = (a_slot.len(), p_slot.len());
        let (ma, mp) = (a_csc.nzval.len(), p_csc.nzval.len());
        Phase {
            slack,
            torques,
            solver: None,
            cones,
            rows: pat.rows,
            a_slot,
            p_slot,
            a_gen: vec![0.0; na],
            a_val: vec![0.0; ma],
            p_gen: vec![0.0; np],
            p_val: vec![0.0; mp],
            q: vec![0.0; nvar],
            q_full: vec![0.0; nbar],
            f: vec![0.0; nbar],
            b_raw: pat.b.clone(),
            b: pat.b,
            tags: pat.tags,
            zero_rows,
            nonneg_rows,
            a_csc,
            p_csc,
            reduced: None,
            used_reduced: false,
            spent: 0,
            fell_through: false,
        }
    }

    /// Sets the reduced program up (programs without the slack only: the slack's variables are
    /// free, the equality always holds).
    fn setup_reduced(
        &mut self,
        settings: &DefaultSettings<f64>,
        shortcut: bool,
    ) -> Result<(), SystemError> {
        let nbar = self.q.len();
        let (e, rows, cones) = (self.zero_rows, self.rows, &self.cones[1..]);
        self.reduced = Reduced::new(nbar, e, rows, cones, settings, shortcut)?;
        Ok(())
    }
}

impl WrenchQp {
    /// Builds the problem's structure (both programs: exact, and with the wrench slack); `data`
    /// starts with G = 0, W_i = 1, J_i = 0, normals +z (planar: +y). The solvers are set up at
    /// the first solve of each program, from that step's values. Allocates everything a solve
    /// needs.
    pub fn new(spec: WrenchQpSpec) -> Result<WrenchQp, SystemError> {
        check_spec(&spec)?;
        let d = spec.dim;
        let mut offsets = vec![0usize];
        for g in &spec.grasps {
            offsets.push(offsets.last().unwrap_or(&0) + g.dim());
        }
        let nbar = *offsets.last().unwrap_or(&0);
        let data = WrenchQpData {
            grasp_map: DMatrix::zeros(d, nbar),
            wrench: DVector::zeros(d),
            reference: DVector::zeros(nbar),
            weights: spec
                .grasps
                .iter()
                .map(|g| DMatrix::identity(g.dim(), g.dim()))
                .collect(),
            normals: spec
                .grasps
                .iter()
                .map(|g| {
                    if g.force_dim == 2 {
                        Vector3::y()
                    } else {
                        Vector3::z()
                    }
                })
                .collect(),
            torque_jacobians: spec
                .grasps
                .iter()
                .map(|g| DMatrix::zeros(g.dim(), g.joints()))
                .collect(),
            torque_offsets: spec
                .grasps
                .iter()
                .map(|g| DVector::zeros(g.joints()))
                .collect(),
        };
        let map = ColumnMap::new(&spec);
        let layout = (&offsets[..], &map);
        let exact = Phase::new(&spec, &data, layout, (false, true));
        let slacked = Phase::new(&spec, &data, layout, (true, true));
        let bounded = spec
            .grasps
            .iter()
            .any(|g| g.tau_min.iter().chain(&g.tau_max).any(|t| t.is_finite()));
        let relaxed = bounded.then(|| Phase::new(&spec, &data, layout, (false, false)));
        let s = &spec.settings;
        let settings = DefaultSettings {
            max_iter: s.max_iter,
            tol_gap_abs: s.tolerance,
            tol_gap_rel: s.tolerance,
            tol_feas: s.tolerance,
            tol_ktratio: s.tolerance.sqrt(),
            reduced_tol_gap_abs: 1e3 * s.tolerance,
            reduced_tol_gap_rel: 1e3 * s.tolerance,
            reduced_tol_feas: 1e3 * s.tolerance,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            max_threads: 1,
            // See the module comment.
            equilibrate_enable: false,
            verbose: false,
            ..DefaultSettings::default()
        };
        // The programs without equilibration are set up now, from their structure (every later
        // solve overwrites all values): the first step costs no more than the others. The slacked
        // program equilibrates from its first step's values, so it is set up then.
        let (mut exact, mut relaxed) = (exact, relaxed);
        exact.setup(&settings)?;
        exact.setup_reduced(&settings, s.shortcut)?;
        if let Some(r) = &mut relaxed {
            r.setup(&settings)?;
            r.setup_reduced(&settings, s.shortcut)?;
        }
        let m = spec.grasps.len();
        let joints: usize = spec.grasps.iter().map(|g| g.joints()).sum();
        Ok(WrenchQp {
            solution: WrenchQpSolution {
                forces: DVector::zeros(nbar),
                wrench_error: DVector::zeros(d),
                infeasible: false,
                status: SolverStatus::Unsolved,
                iterations: 0,
                programs: 0,
                solves: 0,
                shortcut: false,
                cone_active: vec![false; m],
                torque_active: vec![false; joints],
            },
            data,
            settings,
            nbar,
            exact,
            slacked,
            relaxed,
            last: Last::Exact,
            offsets,
            map,
            spec,
        })
    }
}

/// Relative KKT residuals of the last solve (see [`WrenchQp::kkt_residual`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KktResidual {
    /// Stationarity ‖P x + q + Aᵀ z‖∞ / (1 + max(‖P x‖∞, ‖q‖∞, ‖Aᵀ z‖∞)).
    pub dual: f64,
    /// ‖A x + s − b‖∞ / (1 + max(‖A x‖∞, ‖b‖∞)).
    pub primal: f64,
    /// Complementarity |sᵀ z| / (1 + |objective|).
    pub gap: f64,
    /// Largest violation of a cone membership (s ∈ K or z ∈ K*), relative to 1 + ‖s‖∞ or 1 + ‖z‖∞.
    pub cone: f64,
}

impl KktResidual {
    /// The largest of the four.
    pub fn max(&self) -> f64 {
        self.dual.max(self.primal).max(self.gap).max(self.cone)
    }
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, x| a.max(x.abs()))
}

impl WrenchQp {
    /// The problem's structure.
    pub fn spec(&self) -> &WrenchQpSpec {
        &self.spec
    }

    /// Row offsets of the grasps in f (m + 1 entries, the last n̄).
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// The result of the last solve.
    pub fn solution(&self) -> &WrenchQpSolution {
        &self.solution
    }

    /// Constraint rows (equalities + inequalities + cone rows).
    pub fn constraint_rows(&self) -> usize {
        self.exact.rows
    }

    /// Solves with the values in [`Self::data`]; the result is in [`Self::solution`] (also
    /// returned). The exact program (G f = w) first; only when it is infeasible, the program with
    /// the wrench slack. Errors: a non-finite input value; clarabel rejecting the data update.
    pub fn solve(&mut self) -> Result<&WrenchQpSolution, SystemError> {
        let data = &self.data;
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !(finite(data.wrench.as_slice())
            && finite(data.reference.as_slice())
            && finite(data.grasp_map.as_slice()))
        {
            return Err(bad(
                "wrench QP data",
                "a non-finite wrench, reference or grasp map".into(),
            ));
        }
        let (spec, settings) = (&self.spec, &self.settings);
        let (offs, layout) = (&self.offsets[..], (&self.offsets[..], &self.map));
        let solved =
            |s: SolverStatus| matches!(s, SolverStatus::Solved | SolverStatus::AlmostSolved);
        let (mut iterations, mut programs, mut solves) = (0, 0, 0);
        // The relaxed program first (no torque-bound rows, a smaller KKT system): when its split
        // keeps every torque bound with the full program's margin, it is the full program's
        // split (the same objective over a subset of the feasible set holding the minimiser).
        let mut next = Last::Exact;
        let mut torque_margin = 0.0;
        if let Some(rel) = &mut self.relaxed {
            rel.solve(spec, data, layout, settings)?;
            iterations += rel.iterations();
            programs += 1;
            solves += rel.clarabel_solves();
            let status = rel.status();
            if solved(status) {
                let (ok, margin) = torques_hold(rel, spec, data, offs);
                if ok {
                    next = Last::Relaxed;
                    torque_margin = margin;
                }
            } else if matches!(
                status,
                SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
            ) {
                // The cones alone do not admit the wrench: neither do cones and torque bounds.
                next = Last::Slacked;
            }
        }
        if next == Last::Exact {
            self.exact.solve(spec, data, layout, settings)?;
            iterations += self.exact.iterations();
            programs += 1;
            solves += self.exact.clarabel_solves();
            if !solved(self.exact.status()) {
                next = Last::Slacked;
            }
        }
        if next == Last::Slacked {
            self.slacked.solve(spec, data, layout, settings)?;
            iterations += self.slacked.iterations();
            programs += 1;
            solves += 1;
        }
        self.last = next;
        let phase = match (next, &self.relaxed) {
            (Last::Relaxed, Some(r)) => r,
            (Last::Slacked, _) => &self.slacked,
            _ => &self.exact,
        };
        let sol = &mut self.solution;
        read_solution(phase, &self.spec, &self.data, self.nbar, iterations, sol);
        sol.programs = programs;
        sol.solves = solves;
        sol.shortcut = phase.used_reduced && phase.reduced.as_ref().is_some_and(|r| r.shortcut);
        if next == Last::Relaxed {
            torque_activity(
                phase,
                &self.spec,
                &self.data,
                &self.offsets,
                torque_margin,
                sol,
            );
        }
        Ok(&self.solution)
    }

    /// The primal x = [f (; e⁺; e⁻)], cone slack s and dual z of the last solve's program
    /// (clarabel's form `min ½ xᵀPx + qᵀx, A x + s = b, s ∈ K`).
    pub fn raw_solution(&self) -> (&[f64], &[f64], &[f64]) {
        self.last_phase().raw()
    }

    fn last_phase(&self) -> &Phase {
        match (self.last, &self.relaxed) {
            (Last::Relaxed, Some(r)) => r,
            (Last::Slacked, _) => &self.slacked,
            _ => &self.exact,
        }
    }

    /// KKT residuals of the last solve against the unscaled data of the program solved (with its
    /// feasibility margin). Allocates (a check, not a step path).
    pub fn kkt_residual(&self) -> KktResidual {
        self.last_phase().kkt_residual(self.nbar)
    }
}

/// τ_i = J_iᵀ f_i + b_i of grasp `i`'s joint `j` at the split `x`.
fn joint_torque(data: &WrenchQpData, offs: &[usize], i: usize, j: usize, x: &[f64]) -> f64 {
    let col = data.torque_jacobians[i].column(j);
    let f = &x[offs[i]..offs[i] + col.len()];
    data.torque_offsets[i][j] + col.iter().zip(f).map(|(a, b)| a * b).sum::<f64>()
}

/// Whether the relaxed program's split keeps every finite torque bound tightened by the margin
/// the full program would use (its inequalities' right-hand sides are the relaxed program's and
/// the torque rows'); returns that margin too.
fn torques_hold(
    rel: &Phase,
    spec: &WrenchQpSpec,
    data: &WrenchQpData,
    offs: &[usize],
) -> (bool, f64) {
    if rel.solver.is_none() {
        return (false, 0.0);
    }
    let x = &rel.f;
    let lin = rel.zero_rows..rel.zero_rows + rel.nonneg_rows;
    let mut bn = inf_norm(&rel.b_raw[lin]);
    for (i, g) in spec.grasps.iter().enumerate() {
        let off = &data.torque_offsets[i];
        for j in 0..g.joints() {
            for rhs in [g.tau_max[j] - off[j], off[j] - g.tau_min[j]] {
                if rhs.is_finite() {
                    bn = bn.max(rhs.abs());
                }
            }
        }
    }
    let margin = spec.settings.feasibility_margin * (1.0 + bn + inf_norm(data.wrench.as_slice()));
    for (i, g) in spec.grasps.iter().enumerate() {
        for j in 0..g.joints() {
            let tau = joint_torque(data, offs, i, j, x);
            // Not `tau > max − margin`: a NaN keeps the bound violated.
            if !(tau <= g.tau_max[j] - margin && tau >= g.tau_min[j] + margin) {
                return (false, margin);
            }
        }
    }
    (true, margin)
}

/// The torque bounds that bind at the relaxed program's split (as [`read_solution`] classifies
/// the full program's rows).
fn torque_activity(
    rel: &Phase,
    spec: &WrenchQpSpec,
    data: &WrenchQpData,
    offs: &[usize],
    margin: f64,
    out: &mut WrenchQpSolution,
) {
    if rel.solver.is_none() {
        return;
    }
    let x = &rel.f;
    let atol = spec.settings.active_tolerance;
    let mut joint = 0;
    for (i, g) in spec.grasps.iter().enumerate() {
        for j in 0..g.joints() {
            let tau = joint_torque(data, offs, i, j, x);
            let off = data.torque_offsets[i][j];
            let (hi, lo) = (g.tau_max[j] - off - margin, off - g.tau_min[j] - margin);
            let near_hi = hi.is_finite() && g.tau_max[j] - margin - tau <= atol * (1.0 + hi.abs());
            let near_lo = lo.is_finite() && tau - g.tau_min[j] - margin <= atol * (1.0 + lo.abs());
            out.torque_active[joint + j] = near_hi || near_lo;
        }
        joint += g.joints();
    }
}

/// Copies the phase's solution into `out` and classifies the active rows.
fn read_solution(
    ph: &Phase,
    spec: &WrenchQpSpec,
    data: &WrenchQpData,
    nbar: usize,
    iterations: u32,
    out: &mut WrenchQpSolution,
) {
    if ph.solver.is_none() {
        return;
    }
    let s = ph.raw().1;
    out.status = ph.status();
    out.iterations = iterations;
    let solved = matches!(
        out.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    );
    if solved {
        out.forces.as_mut_slice().copy_from_slice(&ph.f[..nbar]);
    } else {
        out.forces.copy_from(&data.reference);
    }
    out.wrench_error.copy_from(&data.wrench);
    out.wrench_error
        .gemv(1.0, &data.grasp_map, &out.forces, -1.0);
    let st = &spec.settings;
    let wn = inf_norm(data.wrench.as_slice());
    out.infeasible = ph.slack
        || !solved
        || inf_norm(out.wrench_error.as_slice()) > st.infeasible_slack * (1.0 + wn);
    out.cone_active.iter_mut().for_each(|a| *a = false);
    out.torque_active.iter_mut().for_each(|a| *a = false);
    if !solved {
        return;
    }
    let atol = st.active_tolerance;
    let lin_end = ph.zero_rows + ph.nonneg_rows;
    for r in ph.zero_rows..lin_end {
        if s[r] <= atol * (1.0 + ph.b[r].abs()) {
            match ph.tags[r] {
                RowTag::Cone(i) => out.cone_active[i] = true,
                RowTag::Torque(j) => out.torque_active[j] = true,
                RowTag::Equality => {}
            }
        }
    }
    let mut r = lin_end;
    while r + 3 <= ph.rows {
        let c = &s[r..r + 3];
        if c[0] - (c[1] * c[1] + c[2] * c[2]).sqrt() <= atol * (1.0 + c[0].abs()) {
            if let RowTag::Cone(i) = ph.tags[r] {
                out.cone_active[i] = true;
            }
        }
        r += 3;
    }
}

impl Phase {
    fn status(&self) -> SolverStatus {
        if let (true, Some(r)) = (self.used_reduced, &self.reduced) {
            return r.status;
        }
        self.solver
            .as_ref()
            .map_or(SolverStatus::Unsolved, |s| s.solution.status)
    }

    /// clarabel solves of the last solve of this program: none when the reduced program's
    /// candidate held, two when the reduced solve fell through to the full one.
    fn clarabel_solves(&self) -> u32 {
        if let (true, Some(r)) = (self.used_reduced, &self.reduced) {
            return u32::from(!r.shortcut);
        }
        1 + self.fell_through as u32
    }

    fn iterations(&self) -> u32 {
        if let (true, Some(r)) = (self.used_reduced, &self.reduced) {
            return r.iterations;
        }
        self.spent + self.solver.as_ref().map_or(0, |s| s.solution.iterations)
    }

    fn raw(&self) -> (&[f64], &[f64], &[f64]) {
        if let (true, Some(r)) = (self.used_reduced, &self.reduced) {
            return (&r.x, &r.s, &r.z);
        }
        match &self.solver {
            Some(s) => (&s.solution.x, &s.solution.s, &s.solution.z),
            None => (&[], &[], &[]),
        }
    }

    /// Fills the program's values from `data` and solves it (setting the solver up at the first
    /// call).
    fn solve(
        &mut self,
        spec: &WrenchQpSpec,
        data: &WrenchQpData,
        layout: (&[usize], &ColumnMap),
        settings: &DefaultSettings<f64>,
    ) -> Result<(), SystemError> {
        self.solve_program(spec, data, layout, settings)?;
        // (`take` leaves an empty vector: no allocation.)
        let mut f = std::mem::take(&mut self.f);
        let x = self.raw().0;
        if x.len() >= layout.1.vars {
            layout.1.expand(data, x, &mut f);
        }
        self.f = f;
        Ok(())
    }

    /// Fills the values and solves the program over its variables x (`ColumnMap`).
    fn solve_program(
        &mut self,
        spec: &WrenchQpSpec,
        data: &WrenchQpData,
        layout: (&[usize], &ColumnMap),
        settings: &DefaultSettings<f64>,
    ) -> Result<(), SystemError> {
        let (offs, map) = layout;
        // A, b in generation order, scattered to CSC order.
        let mut vals = Values {
            k: 0,
            r: 0,
            gen: &mut self.a_gen,
            b: &mut self.b_raw,
        };
        generate(spec, data, layout, (self.slack, self.torques), &mut vals);
        scatter(&self.a_slot, &self.a_gen, &mut self.a_val);
        // q = Sᵀ (−W f_ref) (; 0 for the slack); the slack's weight ρ scaled by the largest
        // weight.
        let mut wmax = 0.0f64;
        for (i, g) in spec.grasps.iter().enumerate() {
            let (o, w) = (offs[i], &data.weights[i]);
            for r in 0..g.dim() {
                let mut acc = 0.0;
                for c in 0..g.dim() {
                    let wrc = if r <= c { w[(r, c)] } else { w[(c, r)] };
                    acc += wrc * data.reference[o + c];
                    wmax = wmax.max(wrc.abs());
                }
                self.q_full[o + r] = -acc;
            }
        }
        self.q.iter_mut().for_each(|v| *v = 0.0);
        for (c, qc) in self.q_full.iter().enumerate() {
            if let Some((col, k)) = map.at(data, c) {
                self.q[col] += k * qc;
            }
        }
        let rho = self.slack.then_some(spec.settings.slack_weight * wmax);
        let mut k = 0;
        let pg = &mut self.p_gen;
        generate_p(spec, data, layout, rho, &mut |_, _, v| {
            pg[k] = v;
            k += 1;
        });
        scatter(&self.p_slot, &self.p_gen, &mut self.p_val);
        let delta = self.tighten(spec, inf_norm(data.wrench.as_slice()));
        self.used_reduced = false;
        self.spent = 0;
        self.fell_through = false;
        if let Some(red) = &mut self.reduced {
            let (a, p) = (&self.a_csc, &self.p_csc);
            let vals = (&self.a_val[..], &self.p_val[..], &self.q[..], &self.b[..]);
            if red.solve(a, p, vals, 0.5 * delta)? {
                // Solved (at reduced accuracy only with the split's own slacks in the cones:
                // `reduced.rs`), or infeasible (the same program: so is the full one);
                // otherwise (iteration limit, numerical trouble) the full program decides.
                let settled = matches!(
                    red.status,
                    SolverStatus::Solved
                        | SolverStatus::AlmostSolved
                        | SolverStatus::PrimalInfeasible
                );
                if settled {
                    self.used_reduced = true;
                    return Ok(());
                }
                self.spent = red.iterations;
                self.fell_through = true;
            }
        }
        match &mut self.solver {
            Some(solver) => {
                let e = |err: clarabel::solver::DataUpdateError| {
                    bad("wrench QP data update", err.to_string())
                };
                solver.update_P(&self.p_val).map_err(e)?;
                solver.update_A(&self.a_val).map_err(e)?;
                solver.update_q(&self.q).map_err(e)?;
                solver.update_b(&self.b).map_err(e)?;
            }
            None => {
                self.a_csc.nzval.copy_from_slice(&self.a_val);
                self.p_csc.nzval.copy_from_slice(&self.p_val);
                self.setup(settings)?;
            }
        }
        if let Some(solver) = &mut self.solver {
            solver.solve();
        }
        Ok(())
    }

    /// Sets clarabel's solver up from the values in `a_csc`, `p_csc`, `q`, `b`.
    fn setup(&mut self, settings: &DefaultSettings<f64>) -> Result<(), SystemError> {
        let (p, a) = (&self.p_csc, &self.a_csc);
        let mut settings = settings.clone();
        // The fallback's slack spans the wrench's magnitude (far beyond the forces' when
        // the wrench is far out of reach): there equilibration is needed.
        settings.equilibrate_enable = self.slack;
        if self.slack {
            // Always feasible (e is free): an infeasibility certificate can only be
            // rounding, so none is accepted.
            settings.tol_infeas_abs = 0.0;
            settings.tol_infeas_rel = 0.0;
            settings.reduced_tol_infeas_abs = 0.0;
            settings.reduced_tol_infeas_rel = 0.0;
        }
        let solver = DefaultSolver::new(p, &self.q, a, &self.b, &self.cones, settings)
            .map_err(|e| bad("wrench QP setup", e.to_string()))?;
        self.solver = Some(solver);
        Ok(())
    }

    /// b = b_raw with every inequality and every cone's head tightened
    /// by the feasibility margin.
    fn tighten(&mut self, spec: &WrenchQpSpec, wrench_norm: f64) -> f64 {
        let first = self.zero_rows;
        let lin_end = self.zero_rows + self.nonneg_rows;
        let bn = inf_norm(&self.b_raw[first..lin_end]);
        let delta = spec.settings.feasibility_margin * (1.0 + bn + wrench_norm);
        self.b.copy_from_slice(&self.b_raw);
        for r in first..lin_end {
            self.b[r] -= delta;
        }
        let mut r = lin_end;
        while r + 3 <= self.rows {
            self.b[r] -= delta;
            r += 3;
        }
        delta
    }

    /// See [`WrenchQp::kkt_residual`].
    fn kkt_residual(&self, nbar: usize) -> KktResidual {
        let (x, s, z) = self.raw();
        let (nvar, rows) = (x.len(), self.rows);
        let (ap, ar) = (&self.a_csc.colptr, &self.a_csc.rowval);
        let (pp, pr) = (&self.p_csc.colptr, &self.p_csc.rowval);
        let mut px = vec![0.0; nvar];
        for c in 0..nvar {
            for k in pp[c]..pp[c + 1] {
                let (r, v) = (pr[k], self.p_val[k]);
                px[r] += v * x[c];
                if r != c {
                    px[c] += v * x[r];
                }
            }
        }
        let mut atz = vec![0.0; nvar];
        let mut ax = vec![0.0; rows];
        for c in 0..nvar {
            for k in ap[c]..ap[c + 1] {
                atz[c] += self.a_val[k] * z[ar[k]];
                ax[ar[k]] += self.a_val[k] * x[c];
            }
        }
        let rd: Vec<f64> = (0..nvar).map(|c| px[c] + self.q[c] + atz[c]).collect();
        let _ = nbar;
        let norm = 1.0 + inf_norm(&px).max(inf_norm(&self.q)).max(inf_norm(&atz));
        let dual = inf_norm(&rd) / norm;
        let rp: Vec<f64> = (0..rows).map(|r| ax[r] + s[r] - self.b[r]).collect();
        let primal = inf_norm(&rp) / (1.0 + inf_norm(&ax).max(inf_norm(&self.b)));
        let obj: f64 = (0..nvar)
            .map(|c| 0.5 * x[c] * px[c] + self.q[c] * x[c])
            .sum();
        let sz: f64 = s.iter().zip(z).map(|(a, b)| a * b).sum();
        let gap = sz.abs() / (1.0 + obj.abs());
        // Cone membership: zero-cone s = 0, nonnegative s, z ≥ 0, SOC s0 ≥ ‖s1‖, z0 ≥ ‖z1‖.
        let (sn, zn) = (1.0 + inf_norm(s), 1.0 + inf_norm(z));
        let mut cone = inf_norm(&s[..self.zero_rows]) / sn;
        let lin_end = self.zero_rows + self.nonneg_rows;
        for r in self.zero_rows..lin_end {
            cone = cone.max((-s[r]).max(0.0) / sn).max((-z[r]).max(0.0) / zn);
        }
        let mut r = lin_end;
        while r + 3 <= rows {
            let sv = s[r] - (s[r + 1] * s[r + 1] + s[r + 2] * s[r + 2]).sqrt();
            let zv = z[r] - (z[r + 1] * z[r + 1] + z[r + 2] * z[r + 2]).sqrt();
            cone = cone.max((-sv).max(0.0) / sn).max((-zv).max(0.0) / zn);
            r += 3;
        }
        KktResidual {
            dual,
            primal,
            gap,
            cone,
        }
    }
}

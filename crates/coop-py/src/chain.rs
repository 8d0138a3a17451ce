//! `coop.Chain`: a kinematic chain from URDF with its preallocated workspace, and the rigid-body
//! algorithms of coop-dynamics on it (world frame; names as Pinocchio's where they exist).

use coop_dynamics::{
    aba, coriolis_matrix, crba, forward_kinematics, jacobian, nonlinear_effects, rnea, Chain,
    JointKind, Workspace,
};
use nalgebra::{DMatrix, Matrix3, Vector3};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{out_matrix, out_vector, triple, vector, with_slice};
use crate::errors::{dynamics_err, urdf_err};

/// A serial chain `base` → `tip` loaded from a URDF, with its workspace. Every algorithm takes
/// float64 arrays of length `dof` and returns new arrays.
#[pyclass(name = "Chain", module = "coop")]
pub struct PyChain {
    chain: Chain,
    ws: Workspace,
}

impl PyChain {
    /// Sets the chain's gravity when `g` differs from it (one rotation into the base frame).
    fn use_gravity(&mut self, g: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let g = match g {
            Some(obj) => triple(obj, "gravity")?,
            None => [0.0, 0.0, -9.81],
        };
        let g = Vector3::from(g);
        if *self.chain.gravity() != g {
            self.chain.set_gravity(g);
        }
        Ok(())
    }

    /// Runs a one-vector algorithm `f(chain, ws, q)`.
    fn run1(
        &mut self,
        q: &Bound<'_, PyAny>,
        f: impl FnOnce(&Chain, &mut Workspace, &[f64]) -> coop_dynamics::Result<()>,
    ) -> PyResult<()> {
        let n = self.chain.dof();
        let q = vector(q, "q", n)?;
        let (chain, ws) = (&self.chain, &mut self.ws);
        with_slice(&q, |q| f(chain, ws, q)).map_err(dynamics_err)
    }

    /// Runs a two-vector algorithm `f(chain, ws, q, b)`, `b` named `b_name`.
    fn run2(
        &mut self,
        q: &Bound<'_, PyAny>,
        b: &Bound<'_, PyAny>,
        b_name: &str,
        f: impl FnOnce(&Chain, &mut Workspace, &[f64], &[f64]) -> coop_dynamics::Result<()>,
    ) -> PyResult<()> {
        let n = self.chain.dof();
        let q = vector(q, "q", n)?;
        let b = vector(b, b_name, n)?;
        let (chain, ws) = (&self.chain, &mut self.ws);
        with_slice(&q, |q| with_slice(&b, |b| f(chain, ws, q, b))).map_err(dynamics_err)
    }
}

#[pymethods]
impl PyChain {
    /// Loads the chain from `base` to `tip` of the URDF file `path`.
    #[staticmethod]
    fn from_urdf(path: std::path::PathBuf, base: &str, tip: &str) -> PyResult<PyChain> {
        let chain = Chain::from_urdf_file(&path, base, tip).map_err(urdf_err)?;
        Ok(PyChain::new(chain))
    }

    /// Loads the chain from `base` to `tip` of a URDF document held in a string.
    #[staticmethod]
    fn from_urdf_string(xml: &str, base: &str, tip: &str) -> PyResult<PyChain> {
        let chain = Chain::from_urdf_str(xml, base, tip).map_err(urdf_err)?;
        Ok(PyChain::new(chain))
    }

    /// Number of moving joints.
    #[getter]
    fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// Names of the moving joints, base to tip.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.chain.joint_names().to_vec()
    }

    /// The base link's name.
    #[getter]
    fn base_link(&self) -> String {
        self.chain.base_link().to_string()
    }

    /// The tip link's name.
    #[getter]
    fn tip_link(&self) -> String {
        self.chain.tip_link().to_string()
    }

    /// Joint torques τ = M(q) q̈ + C(q, q̇) q̇ + G(q) (Pinocchio's `rnea`).
    #[pyo3(signature = (q, qd, qdd, gravity=None))]
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.use_gravity(gravity)?;
        let n = self.chain.dof();
        let (q, qd, qdd) = (
            vector(q, "q", n)?,
            vector(qd, "qd", n)?,
            vector(qdd, "qdd", n)?,
        );
        let (chain, ws) = (&self.chain, &mut self.ws);
        with_slice(&q, |q| {
            with_slice(&qd, |qd| {
                with_slice(&qdd, |qdd| rnea(chain, ws, q, qd, qdd))
            })
        })
        .map_err(dynamics_err)?;
        Ok(out_vector(py, self.ws.tau.as_slice()))
    }

    /// The joint-space inertia matrix M(q), full symmetric (Pinocchio's `crba` fills only the
    /// upper triangle).
    fn crba<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.run1(q, crba)?;
        Ok(out_matrix(py, &self.ws.mass_matrix))
    }

    /// The Coriolis matrix C(q, q̇), Christoffel-consistent (Ṁ − 2C skew-symmetric; Pinocchio's
    /// `computeCoriolisMatrix`).
    fn coriolis<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.run2(q, qd, "qd", coriolis_matrix)?;
        Ok(out_matrix(py, &self.ws.coriolis))
    }

    /// The generalised gravity G(q) (Pinocchio's `computeGeneralizedGravity`).
    #[pyo3(signature = (q, gravity=None))]
    fn generalized_gravity<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.use_gravity(gravity)?;
        self.run1(q, coop_dynamics::gravity)?;
        Ok(out_vector(py, self.ws.gravity_torque.as_slice()))
    }

    /// The nonlinear effects C(q, q̇) q̇ + G(q) (Pinocchio's `nle`).
    #[pyo3(signature = (q, qd, gravity=None))]
    fn nle<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.use_gravity(gravity)?;
        self.run2(q, qd, "qd", nonlinear_effects)?;
        Ok(out_vector(py, self.ws.nonlinear.as_slice()))
    }

    /// Forward dynamics q̈ = M⁻¹ (τ − C q̇ − G) by the articulated-body algorithm (`aba`).
    #[pyo3(signature = (q, qd, tau, gravity=None))]
    fn aba<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.use_gravity(gravity)?;
        let n = self.chain.dof();
        let (q, qd, tau) = (
            vector(q, "q", n)?,
            vector(qd, "qd", n)?,
            vector(tau, "tau", n)?,
        );
        let (chain, ws) = (&self.chain, &mut self.ws);
        with_slice(&q, |q| {
            with_slice(&qd, |qd| with_slice(&tau, |tau| aba(chain, ws, q, qd, tau)))
        })
        .map_err(dynamics_err)?;
        Ok(out_vector(py, self.ws.qdd.as_slice()))
    }

    /// The tip pose world_T_tip as a 4×4 homogeneous matrix.
    fn fk<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.run1(q, forward_kinematics)?;
        let h = self.ws.tip_pose.to_homogeneous();
        Ok(out_matrix(py, &DMatrix::from_fn(4, 4, |i, j| h[(i, j)])))
    }

    /// The tip Jacobian (6, dof), LOCAL_WORLD_ALIGNED: linear rows first, world axes, at the tip
    /// origin (Pinocchio's `computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)`).
    fn jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.run1(q, jacobian)?;
        Ok(out_matrix(py, &self.ws.jacobian))
    }

    /// Kind of each moving joint: "revolute" or "prismatic".
    #[getter]
    fn joint_kinds(&self) -> Vec<&'static str> {
        self.chain
            .joint_kinds()
            .iter()
            .map(|k| match k {
                JointKind::Revolute => "revolute",
                JointKind::Prismatic => "prismatic",
            })
            .collect()
    }

    /// Unit axis of each moving joint in its URDF joint frame, (dof, 3).
    #[getter]
    fn joint_axes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let n = self.chain.dof();
        let axes = DMatrix::from_fn(n, 3, |i, k| {
            self.chain.joint_axis(i).map_or(f64::NAN, |a| a[k])
        });
        out_matrix(py, &axes)
    }

    /// Each moving body's inertia in its URDF joint frame (fixed links lumped in, as coop's
    /// dynamics use them): a list of dicts with `mass`, `com` (3,) and `inertia` (3, 3) about
    /// the centre of mass.
    fn body_inertias<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        (0..self.chain.dof())
            .filter_map(|i| self.chain.body_inertia(i))
            .map(|b| {
                let c = b.com();
                let about_com = b.rotational
                    - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * b.mass;
                let d = PyDict::new(py);
                d.set_item("mass", b.mass)?;
                d.set_item("com", out_vector(py, c.as_slice()))?;
                let m = DMatrix::from_fn(3, 3, |i, j| about_com[(i, j)]);
                d.set_item("inertia", out_matrix(py, &m))?;
                Ok(d)
            })
            .collect()
    }

    /// The world pose of every moving joint's frame (the URDF child link frames) at `q`, as
    /// (dof, 4, 4) homogeneous matrices (Pinocchio's `data.oMi`).
    fn body_poses<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.run1(q, forward_kinematics)?;
        let mut flat = Vec::with_capacity(16 * self.chain.dof());
        for pose in &self.ws.body_poses {
            let h = pose.to_homogeneous();
            for i in 0..4 {
                for j in 0..4 {
                    flat.push(h[(i, j)]);
                }
            }
        }
        let arr = PyArray1::from_vec(py, flat);
        arr.call_method1("reshape", (self.chain.dof(), 4, 4))
    }

    /// The tip link's pose in the last moving joint's frame, 4×4.
    #[getter]
    fn tip_offset<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let h = self.chain.tip_offset().to_homogeneous();
        out_matrix(py, &DMatrix::from_fn(4, 4, |i, j| h[(i, j)]))
    }

    fn __repr__(&self) -> String {
        format!(
            "coop.Chain({} -> {}, dof={})",
            self.chain.base_link(),
            self.chain.tip_link(),
            self.chain.dof()
        )
    }
}

impl PyChain {
    fn new(chain: Chain) -> PyChain {
        let ws = Workspace::new(&chain);
        PyChain { chain, ws }
    }
}

//! `planar.Loops`: the kinematic loops of a model (loop joints and couplings, RBDA chapter 8)
//! from Python, and the ready-made linkages of `planar.models`.
//!
//! A `Loops` holds the model and the engine's `LoopData` (every buffer of the loop algorithms,
//! allocated once, and the choice of independent coordinates). Its methods take arrays and
//! return new ones; the inputs are never changed in place. The constraints are
//! `phi(q) = 0`, `K qd = 0`, `K qdd = k`; with independent coordinates y, `qd = G yd` and
//! `qdd = G ydd + g`; the dynamics are `H qdd + C = tau + K^T lambda`.

use crate::arrays::vector;
use crate::errors::{building, input, to_py};
use crate::model::PyModel;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use planar_multibody::loops::mechanisms::{self, FourBar};
use planar_multibody::loops::{self, Actuation, AssemblyOptions, Independent, LoopData};
use planar_multibody::nalgebra::DMatrix;
use planar_multibody::{LoopJointType, Model};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Two arrays returned together: (G, g) of the projection.
type MatrixAndVector<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// Two vectors returned together: (qdd, lambda) of the forward dynamics.
type TwoVectors<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Adds the class to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLoops>()
}

/// Adds the ready-made linkages and their closed forms to the submodule `models`.
pub(crate) fn register_models(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(four_bar, m)?)?;
    m.add_function(wrap_pyfunction!(four_bar_closed_form, m)?)?;
    m.add_function(wrap_pyfunction!(slider_crank, m)?)?;
    m.add_function(wrap_pyfunction!(slider_crank_closed_form, m)?)?;
    m.add_function(wrap_pyfunction!(five_bar, m)?)?;
    Ok(())
}

/// A matrix as a new numpy array.
fn matrix<'py>(py: Python<'py>, a: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((a.nrows(), a.ncols()), |(i, j)| a[(i, j)]).into_pyarray(py)
}

/// Checks assembly settings: a positive finite tolerance and at least one iteration.
fn assembly_options(tol: f64, max_iterations: i64) -> PyResult<AssemblyOptions> {
    if !(tol.is_finite() && tol > 0.0) {
        return Err(input(format!("tol: must be positive and finite, got {tol}")));
    }
    match usize::try_from(max_iterations) {
        Ok(max_iterations) if max_iterations > 0 => Ok(AssemblyOptions { tol, max_iterations }),
        _ => Err(input(format!("max_iterations: must be at least 1, got {max_iterations}"))),
    }
}

/// Checks that the named arguments of a closed form are finite.
fn finite(values: &[(&str, f64)]) -> PyResult<()> {
    match values.iter().find(|(_, v)| !v.is_finite()) {
        Some((name, v)) => Err(input(format!("{name}: must be finite, got {v}"))),
        None => Ok(()),
    }
}

/// The kinematic loops of a model: its loop joints and couplings with the buffers of the loop
/// algorithms and the choice of independent coordinates (`independent`: joint names, as many
/// as the mechanism's degrees of freedom, or None for the engine's choice from a pivoted QR of
/// K, made again near a singular configuration of the current choice).
#[pyclass(module = "planar", name = "Loops")]
pub(crate) struct PyLoops {
    model: Py<PyModel>,
    ld: LoopData,
}

impl PyLoops {
    /// The model these loops belong to.
    fn engine<'a>(&self, py: Python<'a>) -> Bound<'a, PyModel> {
        self.model.bind(py).clone()
    }

    /// A copy of `qd` made consistent at `q` by `fix` (assembly or projection of velocities).
    fn velocities_by<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        fix: fn(&Model, &mut LoopData, &[f64], &mut [f64]) -> planar_multibody::error::Result<()>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let model = self.engine(py);
        let m = &*model.get().inner;
        let q = vector(q, "q", m.nq())?;
        let mut qd = vector(qd, "qd", m.nq())?.slice().to_vec();
        fix(m, &mut self.ld, q.slice(), &mut qd).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, qd))
    }
}

#[pymethods]
impl PyLoops {
    /// The loops of `model`, with the independent coordinates `independent` (joint names) or
    /// the engine's choice (None). rank_tol: relative pivot below which K loses rank;
    /// repartition_tol: relative pivot of K_z below which the engine chooses again (with
    /// independent=None); singular_tol: below which a configuration is singular for the given
    /// coordinates; allow_redundant: drop dependent constraint rows instead of raising LoopError.
    #[new]
    #[pyo3(signature = (model, independent = None, *, rank_tol = 1e-9, repartition_tol = 1e-3,
                        singular_tol = 1e-9, allow_redundant = false))]
    fn new(
        model: Bound<'_, PyModel>,
        independent: Option<Vec<String>>,
        rank_tol: f64,
        repartition_tol: f64,
        singular_tol: f64,
        allow_redundant: bool,
    ) -> PyResult<Self> {
        for (name, v) in
            [("rank_tol", rank_tol), ("repartition_tol", repartition_tol), ("singular_tol", singular_tol)]
        {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(input(format!("{name}: must be in [0, 1), got {v}")));
            }
        }
        let m = &*model.get().inner;
        let choice = match independent {
            None => Independent::Auto,
            Some(names) => {
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                Independent::named(m, &names).map_err(to_py)?
            }
        };
        let mut ld = LoopData::with_independent(m, choice).map_err(to_py)?;
        ld.settings.rank_tol = rank_tol;
        ld.settings.repartition_tol = repartition_tol;
        ld.settings.singular_tol = singular_tol;
        ld.settings.allow_redundant = allow_redundant;
        Ok(PyLoops { model: model.unbind(), ld })
    }

    /// The model.
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }

    /// Number of constraint rows m: 2 per revolute or prismatic loop joint, 3 per weld, 1 per
    /// coupling.
    #[getter]
    fn n_constraints(&self) -> usize {
        self.ld.rows
    }

    /// The constraint of each row of phi, K and lambda: the loop joint's name, or
    /// "coupling <joint>".
    #[getter]
    fn row_names(&self, py: Python<'_>) -> Vec<String> {
        let model = self.engine(py);
        let m = &*model.get().inner;
        let mut names = Vec::with_capacity(self.ld.rows);
        for l in m.loop_joints() {
            let rows = match l.kind {
                LoopJointType::Revolute | LoopJointType::Prismatic { .. } => 2,
                LoopJointType::Weld => 3,
            };
            names.extend(std::iter::repeat_n(l.name.clone(), rows));
        }
        let joints = m.joint_names_in_order();
        names.extend(m.couplings().iter().map(|c| format!("coupling {}", joints[c.joint])));
        names
    }

    /// Degrees of freedom of the mechanism (nq minus the rank of K at the last partition; nq
    /// minus the number of rows before any call).
    #[getter]
    fn dof(&self) -> usize {
        self.ld.dof()
    }

    /// The independent coordinates of the last call (joint names in the order of yd and ydd);
    /// empty before any call chose them.
    #[getter]
    fn independent(&self, py: Python<'_>) -> Vec<String> {
        if !self.ld.partition_valid {
            return Vec::new();
        }
        let model = self.engine(py);
        let joints = model.get().inner.joint_names_in_order();
        self.ld.y_idx.iter().map(|&j| joints[j].clone()).collect()
    }

    /// The position residual phi(q), shape (m,): metres for a revolute joint's rows, radians
    /// for an orientation row.
    fn residual<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let model = self.engine(py);
        let m = &*model.get().inner;
        let q = vector(q, "q", m.nq())?;
        loops::constraint_residual(m, &mut self.ld, q.slice()).map_err(to_py)?;
        Ok(PyArray1::from_slice(py, self.ld.residual.as_slice()))
    }

    /// The constraint Jacobian K(q) = d phi / d q, shape (m, nq).
    fn jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let model = self.engine(py);
        let m = &*model.get().inner;
        let q = vector(q, "q", m.nq())?;
        loops::constraint_residual(m, &mut self.ld, q.slice()).map_err(to_py)?;
        Ok(matrix(py, &self.ld.k_mat))
    }

    /// A consistent configuration from the guess `q`: the dependent coordinates move by Newton's
    /// method until max |phi| <= tol, the independent ones are held, and the guess selects the
    /// branch. Raises LoopError when the loops cannot close from it.
    #[pyo3(signature = (q, *, tol = 1e-12, max_iterations = 100))]
    fn assemble<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        tol: f64,
        max_iterations: i64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let options = assembly_options(tol, max_iterations)?;
        let model = self.engine(py);
        let m = &*model.get().inner;
        let mut q = vector(q, "q", m.nq())?.slice().to_vec();
        loops::assemble(m, &mut self.ld, &mut q, &options).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, q))
    }

    /// The nearest consistent configuration to `q` (every coordinate moves, by Gauss-Newton
    /// with minimum-norm steps); raises LoopError like `assemble`.
    #[pyo3(signature = (q, *, tol = 1e-12, max_iterations = 100))]
    fn project_positions<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        tol: f64,
        max_iterations: i64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let options = assembly_options(tol, max_iterations)?;
        let model = self.engine(py);
        let m = &*model.get().inner;
        let mut q = vector(q, "q", m.nq())?.slice().to_vec();
        loops::project_positions(m, &mut self.ld, &mut q, &options).map_err(to_py)?;
        Ok(PyArray1::from_vec(py, q))
    }

    /// Consistent velocities at a consistent q: the independent rates of `qd` are held and the
    /// dependent ones follow (qd = G qd_y).
    fn assemble_velocities<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.velocities_by(py, q, qd, loops::assemble_velocities)
    }

    /// The orthogonal projection of `qd` onto K(q) qd = 0 (the smallest change of qd).
    fn project_velocities<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.velocities_by(py, q, qd, loops::project_velocities)
    }

    /// G (nq, dof) and g (nq,) at (q, qd): qd = G yd and qdd = G ydd + g, with the independent
    /// coordinates in `independent`. Raises LoopError at a singular configuration.
    fn projection<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<MatrixAndVector<'py>> {
        let model = self.engine(py);
        let m = &*model.get().inner;
        let (q, qd) = (vector(q, "q", m.nq())?, vector(qd, "qd", m.nq())?);
        let (g_mat, g_vec) = loops::projection(m, &mut self.ld, q.slice(), qd.slice()).map_err(to_py)?;
        Ok((matrix(py, g_mat), PyArray1::from_slice(py, g_vec.as_slice())))
    }

    /// Constrained forward dynamics at (q, qd) under the tree joints' efforts `tau` (nq,) and
    /// the loop motors' efforts `tau_loop` (one per loop joint, non-zero only on actuated ones;
    /// None for none): returns (qdd, lambda) with H qdd + C = tau + K^T lambda and K qdd = k.
    /// method: "projection" (onto the independent coordinates) or "kkt" (Lagrange multipliers).
    /// A revolute loop joint's two entries of lambda are the world force [fx, fy] that its body
    /// A applies to its body B.
    #[pyo3(signature = (q, qd, tau, tau_loop = None, *, method = "projection"))]
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        tau_loop: Option<&Bound<'py, PyAny>>,
        method: &str,
    ) -> PyResult<TwoVectors<'py>> {
        let model = self.engine(py);
        let m = &*model.get().inner;
        let n = m.nq();
        let (q, qd, tau) = (vector(q, "q", n)?, vector(qd, "qd", n)?, vector(tau, "tau", n)?);
        let tau_loop = match tau_loop {
            Some(t) if !t.is_none() => loop_efforts(m, t)?,
            _ => Vec::new(),
        };
        let (q, qd, tau) = (q.slice(), qd.slice(), tau.slice());
        let qdd = match method {
            "projection" => loops::forward_dynamics(m, &mut self.ld, q, qd, tau, &tau_loop),
            "kkt" => loops::forward_dynamics_kkt(m, &mut self.ld, q, qd, tau, &tau_loop),
            other => {
                return Err(input(format!("method: expected \"projection\" or \"kkt\", got {other:?}")));
            }
        }
        .map_err(to_py)?;
        let qdd = PyArray1::from_slice(py, qdd.as_slice());
        Ok((qdd, PyArray1::from_slice(py, self.ld.lambda.as_slice())))
    }

    /// Inverse dynamics at a consistent (q, qd): the efforts of the motors in the tree joints
    /// `actuated` and the actuated loop joints `actuated_loops` that give the independent
    /// accelerations `ydd` (in the order of `independent`). Returns a dict: "u" (the efforts,
    /// tree joints first), "qdd", "lambda", "rank" (of the projected actuation map),
    /// "residual" and "feasible" (whether the motors can produce ydd: exact with as many motors
    /// as degrees of freedom, minimum norm with more, least squares with fewer).
    #[pyo3(signature = (q, qd, ydd, actuated, actuated_loops = Vec::new()))]
    fn inverse_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        ydd: &Bound<'py, PyAny>,
        actuated: Vec<String>,
        actuated_loops: Vec<String>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = self.engine(py);
        let m = &*model.get().inner;
        let n = m.nq();
        let (q, qd) = (vector(q, "q", n)?, vector(qd, "qd", n)?);
        let tree: Vec<&str> = actuated.iter().map(String::as_str).collect();
        let looped: Vec<&str> = actuated_loops.iter().map(String::as_str).collect();
        let mut act = Actuation::new(m, &tree, &looped).map_err(to_py)?;
        // the degrees of freedom are known once the partition is chosen at q
        loops::projection(m, &mut self.ld, q.slice(), qd.slice()).map_err(to_py)?;
        let ydd = vector(ydd, "ydd", self.ld.dof())?;
        let r = loops::inverse_dynamics(m, &mut self.ld, &mut act, q.slice(), qd.slice(), ydd.slice())
            .map_err(to_py)?;
        let d = PyDict::new(py);
        d.set_item("u", PyArray1::from_slice(py, &r.u))?;
        d.set_item("qdd", PyArray1::from_slice(py, &r.qdd))?;
        d.set_item("lambda", PyArray1::from_slice(py, self.ld.lambda.as_slice()))?;
        d.set_item("rank", r.rank)?;
        d.set_item("residual", r.residual)?;
        d.set_item("feasible", r.feasible)?;
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let model = self.engine(py);
        let m = &*model.get().inner;
        format!("Loops(nq={}, constraints={}, loop_joints={})", m.nq(), self.ld.rows, m.loop_joints().len())
    }
}

/// The loop motors' efforts: one per loop joint, zero on the passive ones.
fn loop_efforts(m: &Model, tau_loop: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let joints = m.loop_joints();
    let values = vector(tau_loop, "tau_loop", joints.len())?.slice().to_vec();
    for (l, &u) in joints.iter().zip(&values) {
        if !u.is_finite() {
            return Err(input(format!("tau_loop: non-finite effort {u} for loop joint `{}`", l.name)));
        }
        if u != 0.0 && !l.actuated {
            return Err(input(format!("tau_loop: effort {u} on the passive loop joint `{}`", l.name)));
        }
    }
    Ok(values)
}

/// The four-bar linkage: crank (pivot at the origin, length a), coupler (b), rocker (c, pivot at
/// (d, 0)), closed by the revolute loop joint "loop" at the coupler's and rocker's far ends.
/// Joints: "crank" (its absolute angle), "coupler" (relative to the crank), "rocker" (its
/// absolute angle). Uniform bars of `density` kg/m; gravity along -y. The default is a Grashof
/// crank-rocker.
#[pyfunction]
#[pyo3(signature = (a = 1.0, b = 3.0, c = 2.5, d = 2.8, density = 1.0))]
fn four_bar(a: f64, b: f64, c: f64, d: f64, density: f64) -> PyResult<PyModel> {
    let model = mechanisms::four_bar(&FourBar { a, b, c, d, density }).map_err(|e| building(e, false))?;
    Ok(PyModel::built(model))
}

/// The consistent configuration [crank, coupler, rocker] of `four_bar(a, b, c, d)` at crank
/// angle `theta2` (Freudenstein's equation) on the open branch (`open=True`) or the crossed
/// one, or None where the loop cannot close.
#[pyfunction]
#[pyo3(signature = (theta2, open = true, a = 1.0, b = 3.0, c = 2.5, d = 2.8))]
fn four_bar_closed_form<'py>(
    py: Python<'py>,
    theta2: f64,
    open: bool,
    a: f64,
    b: f64,
    c: f64,
    d: f64,
) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
    finite(&[("theta2", theta2), ("a", a), ("b", b), ("c", c), ("d", d)])?;
    let p = FourBar { a, b, c, d, density: 1.0 };
    Ok(mechanisms::four_bar_closed_form(&p, theta2, open).map(|q| PyArray1::from_slice(py, &q)))
}

/// A slider-crank: crank "crank" (length r, at the origin), connecting rod "rod" (length l,
/// relative to the crank) and a 0.5 kg slider "slider" on a prismatic joint along x at height
/// e, closed by the revolute loop joint "wrist_pin"; bars of 1 kg/m.
#[pyfunction]
#[pyo3(signature = (r = 0.3, l = 1.0, e = 0.1))]
fn slider_crank(r: f64, l: f64, e: f64) -> PyResult<PyModel> {
    let model = mechanisms::slider_crank(r, l, e).map_err(|e| building(e, false))?;
    Ok(PyModel::built(model))
}

/// The closed form of `slider_crank(r, l, e)` at crank angle `theta`: (s, rod_angle), the
/// slider's position along x (ahead of the crank) and the rod's absolute angle, so that
/// q = [theta, rod_angle - theta, s]; None where the rod cannot reach the guide.
#[pyfunction]
#[pyo3(signature = (theta, r = 0.3, l = 1.0, e = 0.1))]
fn slider_crank_closed_form(theta: f64, r: f64, l: f64, e: f64) -> PyResult<Option<(f64, f64)>> {
    finite(&[("theta", theta), ("r", r), ("l", l), ("e", e)])?;
    Ok(mechanisms::slider_crank_closed_form(r, l, [0.0, e], [1.0, 0.0], theta))
}

/// A five-bar parallel robot: motors "motor_left" at (-s/2, 0) and "motor_right" at (s/2, 0),
/// proximal links of length l1, distal links of length l2 ("elbow_left", "elbow_right",
/// relative), closed at the end effector by the revolute loop joint "end_effector"; frame
/// "tool" at the left distal link's tip. Two degrees of freedom.
#[pyfunction]
#[pyo3(signature = (s = 0.4, l1 = 0.3, l2 = 0.4))]
fn five_bar(s: f64, l1: f64, l2: f64) -> PyResult<PyModel> {
    let model = mechanisms::five_bar(s, l1, l2).map_err(|e| building(e, false))?;
    Ok(PyModel::built(model))
}

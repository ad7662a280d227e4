//! `planar.BalanceSystem`: the balance plugin's plant model of a robot on one point of support,
//! and its gains at a state as a dict. It keeps its `Model` so that it pickles as
//! `(model, support, G)` and the model as its own recipe.

use crate::arrays::{rows, vector};
use crate::errors::{PlanarError, to_py};
use crate::model::PyModel;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use planar_balance::experiment::balance_support_angle;
use planar_balance::gains::{PlantGains, TimeConstant, Workspace, plant_gains};
use planar_balance::{BalanceSystem, Error, Mapping};
use planar_multibody::nalgebra::DMatrix;
use pyo3::create_exception;
use pyo3::prelude::*;
use pyo3::types::{PyComplex, PyDict, PyTuple};

create_exception!(
    planar,
    BalanceError,
    PlanarError,
    "A robot that cannot balance as asked: its support, mapping or state."
);

/// Adds the class and its exception to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("BalanceError", m.py().get_type::<BalanceError>())?;
    m.add_class::<PyBalanceSystem>()
}

/// The Python exception of a balance error: the engine's errors keep their classes.
pub(crate) fn balance_err(e: Error) -> PyErr {
    match e {
        Error::Model(e) => to_py(e),
        other => BalanceError::new_err(other.to_string()),
    }
}

/// A robot balancing on its passive support joint (a revolute joint on the fixed base, an
/// ancestor of every body), with the fictitious joint 0 of the paper's eq. 7 and the mapping G
/// of eq. 43 (n_a x n_a, n_a the number of joints besides the support; by default the identity:
/// y2 is the first actuated joint).
#[pyclass(module = "planar", name = "BalanceSystem")]
pub(crate) struct PyBalanceSystem {
    pub(crate) system: BalanceSystem,
    workspace: Workspace,
    /// The model it was made from, for pickling and for the controllers made from it.
    pub(crate) model: Py<PyModel>,
}

impl PyBalanceSystem {
    /// Wraps an engine system made from `model` (a controller's copy of its system).
    pub(crate) fn wrap(system: BalanceSystem, model: Py<PyModel>) -> Self {
        let workspace = Workspace::new(&system);
        PyBalanceSystem { system, workspace, model }
    }
}

/// G as a 2-D array.
pub(crate) fn mapping_array<'py>(py: Python<'py>, g: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((g.nrows(), g.ncols()), |(i, j)| g[(i, j)]).into_pyarray(py)
}

#[pymethods]
impl PyBalanceSystem {
    #[new]
    #[pyo3(signature = (model, support = "q1", G = None))]
    #[allow(non_snake_case)]
    fn new(model: &Bound<'_, PyModel>, support: &str, G: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let handle = model.clone().unbind();
        let model = &*model.get().inner;
        let system = match G {
            None => BalanceSystem::with_identity(model, support),
            Some(g) => {
                let n_a = model.nq().saturating_sub(1);
                let (_, values) = rows(g, "G", Some(n_a), n_a)?;
                let g = DMatrix::from_row_slice(n_a, n_a, values.slice());
                Mapping::new(g).and_then(|m| BalanceSystem::new(model, support, m))
            }
        }
        .map_err(balance_err)?;
        Ok(PyBalanceSystem::wrap(system, handle))
    }

    /// The model.
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }

    /// The mapping G of eq. 43, (n_a, n_a).
    #[getter]
    #[allow(non_snake_case)]
    fn G<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mapping_array(py, self.system.mapping().g())
    }

    /// The support joint's name.
    #[getter]
    fn support(&self) -> String {
        self.system.support_joint().to_string()
    }

    /// Number of actuated joints n_a.
    #[getter]
    fn n_actuated(&self) -> usize {
        self.system.n_actuated()
    }

    /// The plant gains at the state (q, qd) of the model (support joint first), as a dict: Y1,
    /// Y2, Y3 (eqs. 11, 39), D, E (eqs. 12, 40), Tc (eqs. 16-19: a float, an imaginary complex
    /// number for a stable equilibrium, inf at the boundary), Gv and Gv_joints (eq. 23), L, Ldot,
    /// Lddot (eqs. 5, 2, 8), p0, H01, H11, H02, H12, H03, H13, mass, support, com (relative to
    /// the support), com_vel, Y1dot, Y3_y3dot, y, yd and the warnings low_velocity_gain, low_y1.
    fn gains<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.system.nv();
        let (q, qd) = (vector(q, "q", n)?, vector(qd, "qd", n)?);
        let g = plant_gains(&self.system, &mut self.workspace, q.slice(), qd.slice()).map_err(balance_err)?;
        gains_dict(py, g)
    }

    /// A copy of `q` whose support angle puts the centre of mass straight above the support
    /// point, the other joints as given (a balanced pose at rest: L = 0); raises BalanceError
    /// where the centre of mass is at the support point.
    fn balanced<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut q = vector(q, "q", self.system.nv())?.slice().to_vec();
        balance_support_angle(self.system.model(), self.system.support_joint(), &mut q)
            .map_err(balance_err)?;
        Ok(q.into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        format!(
            "BalanceSystem(support={:?}, n_actuated={})",
            self.system.support_joint(),
            self.system.n_actuated()
        )
    }

    /// Pickling: `(BalanceSystem, (model, support, G))`; the model pickles as its recipe.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let this = slf.borrow();
        let args = (this.model.clone_ref(py), this.system.support_joint(), this.G(py));
        Ok((slf.get_type().into_any(), args.into_pyobject(py)?))
    }
}

/// The gains as a dict of floats, lists and booleans.
pub(crate) fn gains_dict<'py>(py: Python<'py>, g: &PlantGains) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("Y1", g.y1)?;
    d.set_item("Y2", g.y2)?;
    d.set_item("Y3", g.y3.clone())?;
    d.set_item("D", g.d)?;
    d.set_item("E", g.e.clone())?;
    match g.tc {
        TimeConstant::Real(t) => d.set_item("Tc", t)?,
        TimeConstant::Imaginary(t) => d.set_item("Tc", PyComplex::from_doubles(py, 0.0, t))?,
        TimeConstant::Unbounded => d.set_item("Tc", f64::INFINITY)?,
    }
    d.set_item("Gv", g.gv)?;
    d.set_item("Gv_joints", g.gv_joints.clone())?;
    d.set_item("L", g.l)?;
    d.set_item("Ldot", g.l_dot)?;
    d.set_item("Lddot", g.l_ddot)?;
    d.set_item("p0", g.p0)?;
    d.set_item("H01", g.h01)?;
    d.set_item("H11", g.h11)?;
    d.set_item("H02", g.h02)?;
    d.set_item("H12", g.h12)?;
    d.set_item("H03", g.h03.clone())?;
    d.set_item("H13", g.h13.clone())?;
    d.set_item("mass", g.mass)?;
    d.set_item("support", g.support)?;
    d.set_item("com", g.com)?;
    d.set_item("com_vel", g.com_vel)?;
    d.set_item("Y1dot", g.y1_dot)?;
    d.set_item("Y3_y3dot", g.y3_y3dot)?;
    d.set_item("y", g.y.clone())?;
    d.set_item("yd", g.yd.clone())?;
    d.set_item("low_velocity_gain", g.low_velocity_gain)?;
    d.set_item("low_y1", g.low_y1)?;
    Ok(d)
}

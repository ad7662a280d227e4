//! `planar.Controller` and `planar.Reference`: the balance controller of the paper's eqs. 26,
//! 30-33 and 41-43 (`planar_balance::Controller`) one step at a time, with its settings as
//! keyword arguments, and the commanded motion in y coordinates.
//!
//! A controller owns a copy of its `BalanceSystem` (a later `set_mapping` changes that copy
//! only) and the model it came from, so that it pickles as the system and the settings. What
//! a pickle does not keep: the output of the last step and the state of the optional low-pass
//! filter on `Y3 . yd3`, which restarts from the next value, as after a `set_mapping`.

use crate::arrays::{rows, shape_text, vector};
use crate::balance::{PyBalanceSystem, balance_err, gains_dict, mapping_array};
use crate::errors::input;
use crate::model::PyModel;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLikeDyn, PyUntypedArrayMethods};
use planar_balance::{Controller, FeedForward, LowPass, Output, Poles, Reference, Settings, Y1Dot};
use planar_multibody::Model;
use planar_multibody::nalgebra::{Complex, DMatrix};
use pyo3::prelude::*;
use pyo3::types::{PyComplex, PyDict, PyList, PyString, PyTuple, PyType};

/// Adds the classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyController>()?;
    m.add_class::<PyReference>()
}

/// The most actuated joints a `Reference.zero` is made for (a model's joints are fewer).
const MAX_ACTUATED: usize = 1_000_000;

/// The feed-forward choices by their Python names.
const FEEDFORWARD: [(&str, FeedForward); 4] = [
    ("none", FeedForward::None),
    ("ramp", FeedForward::Ramp),
    ("parabola", FeedForward::Parabola),
    ("paper", FeedForward::Paper),
];

/// The readings of dY1/dt in eq. 32 by their Python names.
const Y1DOT: [(&str, Y1Dot); 2] = [("exact", Y1Dot::Exact), ("neglect", Y1Dot::Neglect)];

/// The value of `name` among `choices`, else an `InputError` listing them.
fn choice<T: Copy>(what: &str, name: &str, choices: &[(&str, T)]) -> PyResult<T> {
    choices.iter().find(|(n, _)| *n == name).map(|(_, v)| *v).ok_or_else(|| {
        let names: Vec<String> = choices.iter().map(|(n, _)| format!("{n:?}")).collect();
        input(format!("{what}: expected one of {}, got {name:?}", names.join(", ")))
    })
}

/// The Python name of a choice.
fn name_of<T: PartialEq>(value: T, choices: &[(&'static str, T)]) -> &'static str {
    choices.iter().find(|(_, v)| *v == value).map_or("?", |(n, _)| n)
}

/// Four poles, each a real or complex number.
fn four_poles(obj: &Bound<'_, PyAny>) -> PyResult<[Complex<f64>; 4]> {
    let bad = || input("poles: expected four numbers (real or complex), the roots of eq. 28".to_string());
    if obj.is_instance_of::<PyString>() {
        return Err(bad());
    }
    let mut z = Vec::new();
    for item in obj.try_iter().map_err(|_| bad())? {
        let item = item?;
        let value = if let Ok(c) = item.cast::<PyComplex>() {
            Complex::new(c.real(), c.imag())
        } else if let Ok(x) = item.extract::<f64>() {
            Complex::new(x, 0.0)
        } else {
            return Err(bad());
        };
        z.push(value);
    }
    <[Complex<f64>; 4]>::try_from(z)
        .map_err(|z| input(format!("poles: expected four poles, got {}", z.len())))
}

/// The engine's settings from the keyword arguments (`None`: the engine's default).
fn settings(
    p: Option<f64>,
    poles: Option<&Bound<'_, PyAny>>,
    polynomial: Option<&Bound<'_, PyAny>>,
    feedforward: &str,
    y1dot: &str,
    y3_poles: Option<&Bound<'_, PyAny>>,
    y3_filter: Option<&Bound<'_, PyAny>>,
    friction: Option<f64>,
) -> PyResult<Settings> {
    let mut s = Settings::default();
    s.poles = match (p, poles, polynomial) {
        (None, None, None) => s.poles,
        (Some(p), None, None) => Poles::Repeated(p),
        (None, Some(z), None) => Poles::Four(four_poles(z)?),
        (None, None, Some(c)) => {
            let c = vector(c, "polynomial", 4)?;
            let c = c.slice();
            Poles::Polynomial([c[0], c[1], c[2], c[3]])
        }
        _ => return Err(input("p, poles, polynomial: give at most one of them".to_string())),
    };
    s.feedforward = choice("feedforward", feedforward, &FEEDFORWARD)?;
    s.y1_dot = choice("y1dot", y1dot, &Y1DOT)?;
    if let Some(y3) = y3_poles {
        let v = vector(y3, "y3_poles", 2)?;
        s.y3_poles = [v.slice()[0], v.slice()[1]];
    }
    if let Some(f) = y3_filter
        && !f.is_none()
    {
        let v = vector(f, "y3_filter", 2)?;
        s.y3_filter = Some(LowPass { time_constant: v.slice()[0], sample_period: v.slice()[1] });
    }
    s.friction = friction;
    Ok(s)
}

/// The balance controller of eq. 26 (pole placement, the feed-forward of eqs. 31, 32, 41) with a
/// PD law for y3 and the torques of eqs. 42, 43, around a copy of a `BalanceSystem`.
#[pyclass(module = "planar", name = "Controller")]
pub(crate) struct PyController {
    controller: Controller,
    model: Py<PyModel>,
    /// `y` of the state of a step without a reference, to hold it.
    y: Vec<f64>,
}

#[pymethods]
impl PyController {
    /// A controller for `system`. p: all four closed-loop poles at -p (eq. 30; 7 rad/s when
    /// none of p, poles, polynomial is given); poles: four poles (real or complex, in conjugate
    /// pairs); polynomial: the monic characteristic polynomial [a3, a2, a1, a0] of eq. 28;
    /// feedforward: "none", "ramp" (eq. 31), "parabola" (eqs. 31, 32) or "paper" (eqs. 41, 32,
    /// the default); y1dot: dY1/dt in eq. 32, "exact" (default) or "neglect"; y3_poles: the
    /// poles -a, -b of the y3 PD law (default (14, 14)); y3_filter: None or (time constant,
    /// sample period) of a low-pass filter on Y3 . yd3 in eq. 41; friction: the friction
    /// coefficient available at the support, for the slip warning (None). Raises BalanceError
    /// for a setting outside its domain, InputError for an argument of the wrong kind.
    #[new]
    #[pyo3(signature = (
        system, *, p = None, poles = None, polynomial = None, feedforward = "paper", y1dot = "exact",
        y3_poles = None, y3_filter = None, friction = None
    ))]
    fn new(
        system: PyRef<'_, PyBalanceSystem>,
        p: Option<f64>,
        poles: Option<&Bound<'_, PyAny>>,
        polynomial: Option<&Bound<'_, PyAny>>,
        feedforward: &str,
        y1dot: &str,
        y3_poles: Option<&Bound<'_, PyAny>>,
        y3_filter: Option<&Bound<'_, PyAny>>,
        friction: Option<f64>,
    ) -> PyResult<Self> {
        let s = settings(p, poles, polynomial, feedforward, y1dot, y3_poles, y3_filter, friction)?;
        let controller = Controller::new(system.system.clone(), s).map_err(balance_err)?;
        let y = vec![0.0; controller.system().n_actuated()];
        Ok(PyController { controller, model: system.model.clone_ref(system.py()), y })
    }

    /// One control step at time t and state (q, qd) (support joint first), tracking
    /// `reference` (a Reference; None holds the current y still). Returns a dict: tau (the
    /// joint torques, model order, the support's 0; eq. 43), qdd (the joint accelerations
    /// they cause), u ([u2; u3] of eq. 42), ydd, tau0 (the horizontal ground force commanded),
    /// Lddd (eq. 26), Lc ([Lc, Lc dot, Lc ddot]), y3_signal (Y3 . yd3 after the filter),
    /// gains ({kdd, kd, kL, kq}), polynomial, ground_reaction ({fx, fy, moment,
    /// friction_needed}), diagnostics ({low_velocity_gain, low_y1, lifts_off, slips,
    /// effort_exceeded}) and warnings (the diagnostics as sentences).
    #[pyo3(signature = (t, q, qd, reference = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        reference: Option<PyRef<'py, PyReference>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let system = self.controller.system();
        let (n, na) = (system.nv(), system.n_actuated());
        let (q, qd) = (vector(q, "q", n)?, vector(qd, "qd", n)?);
        let held;
        let reference = match &reference {
            Some(r) => {
                if r.inner.y3.len() != na - 1 {
                    return Err(input(format!(
                        "reference: y3 has {} row(s), this system has {} y3 coordinate(s) (n_a - 1)",
                        r.inner.y3.len(),
                        na - 1
                    )));
                }
                &r.inner
            }
            None => {
                system.y_from_q(q.slice(), &mut self.y).map_err(balance_err)?;
                held = Reference::hold(&self.y);
                &held
            }
        };
        self.controller.step(t, q.slice(), qd.slice(), reference).map_err(balance_err)?;
        output_dict(py, self.controller.output(), self.controller.system().model())
    }

    /// The plant gains of the last step (as `BalanceSystem.gains` gives them; zeros before the
    /// first step).
    #[getter]
    fn plant_gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        gains_dict(py, self.controller.plant_gains())
    }

    /// Redefines y2 and y3 by a new mapping G (n_a x n_a) while running, as the paper does at
    /// 13.5 s; later references are in the new coordinates, and the y3 filter restarts. On an
    /// error the previous G is kept.
    #[allow(non_snake_case)]
    fn set_mapping(&mut self, G: &Bound<'_, PyAny>) -> PyResult<()> {
        let na = self.controller.system().n_actuated();
        let (_, values) = rows(G, "G", Some(na), na)?;
        self.controller.set_mapping(&DMatrix::from_row_slice(na, na, values.slice())).map_err(balance_err)
    }

    /// The mapping G in use, (n_a, n_a).
    #[getter]
    #[allow(non_snake_case)]
    fn G<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mapping_array(py, self.controller.mapping().g())
    }

    /// A copy of the controller's balance system, with its current G.
    #[getter]
    fn system(&self, py: Python<'_>) -> PyBalanceSystem {
        PyBalanceSystem::wrap(self.controller.system().clone(), self.model.clone_ref(py))
    }

    /// The four poles at -p (eq. 30), or None when the poles or the polynomial were given.
    #[getter]
    fn p(&self) -> Option<f64> {
        match self.controller.settings().poles {
            Poles::Repeated(p) => Some(p),
            _ => None,
        }
    }

    /// The four poles as given (complex numbers), or None when p or the polynomial was given.
    #[getter]
    fn poles<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyList>>> {
        match self.controller.settings().poles {
            Poles::Four(z) => {
                Ok(Some(PyList::new(py, z.iter().map(|z| PyComplex::from_doubles(py, z.re, z.im)))?))
            }
            _ => Ok(None),
        }
    }

    /// The closed-loop characteristic polynomial [a3, a2, a1, a0] (eq. 28), whichever way the
    /// poles were given.
    #[getter]
    fn polynomial<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = self.controller.settings().poles.polynomial().map_err(balance_err)?;
        Ok(PyArray1::from_slice(py, &c))
    }

    /// The feed-forward: "none", "ramp", "parabola" or "paper".
    #[getter]
    fn feedforward(&self) -> &'static str {
        name_of(self.controller.settings().feedforward, &FEEDFORWARD)
    }

    /// dY1/dt in eq. 32: "exact" or "neglect".
    #[getter]
    fn y1dot(&self) -> &'static str {
        name_of(self.controller.settings().y1_dot, &Y1DOT)
    }

    /// The poles -a, -b of the y3 PD law, (a, b).
    #[getter]
    fn y3_poles(&self) -> (f64, f64) {
        let [a, b] = self.controller.settings().y3_poles;
        (a, b)
    }

    /// The low-pass filter on Y3 . yd3, (time constant, sample period), or None.
    #[getter]
    fn y3_filter(&self) -> Option<(f64, f64)> {
        self.controller.settings().y3_filter.map(|f| (f.time_constant, f.sample_period))
    }

    /// The friction coefficient for the slip warning, or None.
    #[getter]
    fn friction(&self) -> Option<f64> {
        self.controller.settings().friction
    }

    /// The settings as the keyword arguments that make this controller again:
    /// `Controller(system, **controller.settings)`.
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        match self.controller.settings().poles {
            Poles::Repeated(p) => d.set_item("p", p)?,
            Poles::Four(_) => d.set_item("poles", self.poles(py)?)?,
            Poles::Polynomial(c) => d.set_item("polynomial", c.to_vec())?,
        }
        d.set_item("feedforward", self.feedforward())?;
        d.set_item("y1dot", self.y1dot())?;
        d.set_item("y3_poles", self.y3_poles())?;
        d.set_item("y3_filter", self.y3_filter())?;
        d.set_item("friction", self.friction())?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let s = self.controller.settings();
        let poles = match s.poles {
            Poles::Repeated(p) => format!("p={p}"),
            Poles::Four(z) => format!("poles={z:?}"),
            Poles::Polynomial(c) => format!("polynomial={c:?}"),
        };
        format!(
            "Controller(support={:?}, {poles}, feedforward={:?}, y1dot={:?})",
            self.controller.system().support_joint(),
            self.feedforward(),
            self.y1dot()
        )
    }

    /// Pickling: `(Controller._from_state, (system, settings))`, the system with the current G;
    /// the last output and the filter's state are not kept.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let this = slf.borrow();
        let system = Bound::new(py, this.system(py))?;
        let args = (system, this.settings(py)?).into_pyobject(py)?;
        Ok((slf.get_type().getattr("_from_state")?, args))
    }

    /// Makes a controller again from the state of `__reduce__`.
    #[classmethod]
    fn _from_state<'py>(
        cls: &Bound<'py, PyType>,
        system: &Bound<'py, PyBalanceSystem>,
        settings: &Bound<'py, PyDict>,
    ) -> PyResult<Bound<'py, PyAny>> {
        cls.call((system,), Some(settings))
    }
}

/// A step's output as a dict of numpy arrays, floats and dicts.
fn output_dict<'py>(py: Python<'py>, out: &Output, model: &Model) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("tau", PyArray1::from_slice(py, &out.tau))?;
    d.set_item("qdd", PyArray1::from_slice(py, &out.qdd))?;
    d.set_item("u", PyArray1::from_slice(py, &out.u))?;
    d.set_item("ydd", PyArray1::from_slice(py, &out.ydd))?;
    d.set_item("tau0", out.tau0)?;
    d.set_item("Lddd", out.l_ddd)?;
    d.set_item("Lc", PyArray1::from_slice(py, &out.l_ref))?;
    d.set_item("y3_signal", out.y3_signal)?;
    let k = PyDict::new(py);
    k.set_item("kdd", out.gains.kdd)?;
    k.set_item("kd", out.gains.kd)?;
    k.set_item("kL", out.gains.kl)?;
    k.set_item("kq", out.gains.kq)?;
    d.set_item("gains", k)?;
    d.set_item("polynomial", PyArray1::from_slice(py, &out.polynomial))?;
    let g = PyDict::new(py);
    g.set_item("fx", out.ground.fx)?;
    g.set_item("fy", out.ground.fy)?;
    g.set_item("moment", out.ground.moment)?;
    g.set_item("friction_needed", out.ground.friction_needed)?;
    d.set_item("ground_reaction", g)?;
    let w = &out.diagnostics;
    let diag = PyDict::new(py);
    diag.set_item("low_velocity_gain", w.low_velocity_gain)?;
    diag.set_item("low_y1", w.low_y1)?;
    diag.set_item("lifts_off", w.lifts_off)?;
    diag.set_item("slips", w.slips)?;
    diag.set_item("effort_exceeded", PyArray1::from_slice(py, &w.effort_exceeded))?;
    d.set_item("diagnostics", diag)?;
    d.set_item("warnings", w.messages(model))?;
    Ok(d)
}

/// An array argument of any float64-convertible kind, as (shape, values in row-major order);
/// else an `InputError` naming `name` and the shapes it takes.
fn array(obj: &Bound<'_, PyAny>, name: &str, shapes: &str) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let a = obj
        .extract::<PyArrayLikeDyn<'_, f64, AllowTypeChange>>()
        .map_err(|_| input(format!("{name}: expected a float64 array of shape {shapes}")))?;
    Ok((a.shape().to_vec(), a.as_array().iter().copied().collect()))
}

/// The commanded motion in y coordinates (`y = G^-1 q_a`): y2's [position, velocity,
/// acceleration, jerk] and one [position, velocity, acceleration] per y3 coordinate.
#[pyclass(module = "planar", name = "Reference", frozen)]
pub(crate) struct PyReference {
    inner: Reference,
}

#[pymethods]
impl PyReference {
    /// y2: a position (held still) or [position, velocity, acceleration, jerk]; y3: one row
    /// per y3 coordinate (n_a - 1 of them), positions held still (shape (k,)) or [position,
    /// velocity, acceleration] rows (shape (k, 3)). Every value must be finite.
    #[new]
    #[pyo3(signature = (y2 = None, y3 = None))]
    fn new(y2: Option<&Bound<'_, PyAny>>, y3: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let y2 = match y2 {
            None => [0.0; 4],
            Some(v) => match v.extract::<f64>() {
                Ok(x) => [x, 0.0, 0.0, 0.0],
                Err(_) => {
                    let (shape, v) = array(v, "y2", "(4,) or a number")?;
                    if shape != [4] {
                        return Err(input(format!(
                            "y2: expected a number or shape (4,) [pos, vel, acc, jerk], got {}",
                            shape_text(&shape)
                        )));
                    }
                    [v[0], v[1], v[2], v[3]]
                }
            },
        };
        let y3 = match y3 {
            None => Vec::new(),
            Some(v) if v.is_none() => Vec::new(),
            Some(v) => {
                let (shape, v) = array(v, "y3", "(k,) or (k, 3)")?;
                match shape.as_slice() {
                    [_] => v.iter().map(|&p| [p, 0.0, 0.0]).collect(),
                    [_, 3] => v.chunks_exact(3).map(|r| [r[0], r[1], r[2]]).collect(),
                    _ => {
                        return Err(input(format!(
                            "y3: expected shape (k,) (positions) or (k, 3) [pos, vel, acc], got {}",
                            shape_text(&shape)
                        )));
                    }
                }
            }
        };
        if y2.iter().chain(y3.iter().flatten()).any(|x| !x.is_finite()) {
            return Err(input("reference: non-finite value in y2 or y3".to_string()));
        }
        Ok(PyReference { inner: Reference { y2, y3 } })
    }

    /// Hold the positions y = [y2, y3...] still.
    #[staticmethod]
    fn hold(y: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (shape, v) = array(y, "y", "(n_a,)")?;
        if shape.len() != 1 || shape[0] == 0 {
            return Err(input(format!("y: expected shape (n_a,) with n_a >= 1, got {}", shape_text(&shape))));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(input("y: non-finite value".to_string()));
        }
        Ok(PyReference { inner: Reference::hold(&v) })
    }

    /// Hold everything at zero, for n_a actuated joints.
    #[staticmethod]
    fn zero(n_a: usize) -> PyResult<Self> {
        if n_a == 0 || n_a > MAX_ACTUATED {
            return Err(input(format!(
                "n_a: a balance system has 1 to {MAX_ACTUATED} actuated joints, got {n_a}"
            )));
        }
        Ok(PyReference { inner: Reference::zero(n_a) })
    }

    /// y2's [position, velocity, acceleration, jerk].
    #[getter]
    fn y2<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.y2)
    }

    /// The y3 rows [position, velocity, acceleration], shape (n_a - 1, 3).
    #[getter]
    fn y3<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.inner.y3.iter().map(|r| r.to_vec()).collect();
        if rows.is_empty() {
            return Ok(PyArray2::zeros(py, [0, 3], false));
        }
        PyArray2::from_vec2(py, &rows).map_err(|e| input(e.to_string()))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<PyReference>().is_ok_and(|o| o.get().inner == self.inner)
    }

    fn __repr__(&self) -> String {
        format!("Reference(y2={:?}, y3={:?})", self.inner.y2, self.inner.y3)
    }

    /// Pickling: `(Reference, (y2, y3))`.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let r = &slf.get().inner;
        let y3: Vec<Vec<f64>> = r.y3.iter().map(|x| x.to_vec()).collect();
        let y3 = if y3.is_empty() { None } else { Some(y3) };
        Ok((slf.get_type().into_any(), (r.y2.to_vec(), y3).into_pyobject(py)?))
    }
}

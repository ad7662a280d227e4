//! `planar.Model`, `planar.Data` and the ready-made models of `planar.models`.
//!
//! A `Model` keeps the recipe it was made from (the URDF text and the load options, or the name
//! and arguments of a ready-made model) beside the engine's model: the engine has no
//! serialisation, so pickling stores the recipe and unpickling makes the model again from it,
//! which gives the same model (loading is deterministic). A model made in code (`ModelBuilder`,
//! the ready-made linkages) has no such recipe and pickles as its full description instead.

use crate::errors::{ModelError, UrdfError, building, to_py};
use planar_multibody::urdf::{self, LoadOptions, PlaneChoice};
use planar_multibody::{Data, Model, models, reroot};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};
use std::path::PathBuf;
use std::sync::Arc;

/// The version of the pickled state, checked when it is read back.
const STATE_FORMAT: u32 = 1;

/// The largest ready-made revolute chain: its `Data` holds two n x n matrices.
const MAX_CHAIN: usize = 10_000;

/// How a model was made, enough to make it again.
#[derive(Clone, Debug)]
enum Recipe {
    /// A URDF, from its text and the load options.
    Urdf { text: String, options: UrdfOptions },
    /// `models.triple_pendulum()`.
    TriplePendulum,
    /// `models.double_pendulum()`.
    DoublePendulum,
    /// `models.upright_chain(lengths, masses)`.
    UprightChain { lengths: Vec<f64>, masses: Vec<f64> },
    /// `models.revolute_chain(n)`.
    RevoluteChain { n: usize },
    /// `models.sagittal_biped()`.
    SagittalBiped,
    /// A model with no recipe of its own (from `ModelBuilder`, or a ready-made linkage): it
    /// pickles as its full description (`description.rs`).
    Built,
}

/// The load options that `Model.from_urdf` exposes.
#[derive(Clone, Debug)]
struct UrdfOptions {
    plane: PlaneChoice,
    locks: Vec<(String, f64)>,
    lock_nonplanar: bool,
    floating: bool,
}

impl UrdfOptions {
    /// The engine's options. Meshes are not read: a `Model` carries no geometry, and without a
    /// density they do not change the mass properties.
    fn load_options(&self) -> LoadOptions {
        LoadOptions {
            plane: self.plane.clone(),
            locks: self.locks.clone(),
            lock_nonplanar: self.lock_nonplanar,
            floating_base: self.floating,
            read_meshes: false,
            ..LoadOptions::default()
        }
    }
}

impl Recipe {
    /// Makes the model.
    fn build(&self) -> PyResult<Model> {
        match self {
            Recipe::Urdf { text, options } => {
                urdf::load(text, &options.load_options()).map(|(m, _)| m).map_err(|e| building(e, true))
            }
            Recipe::TriplePendulum => Ok(models::triple_pendulum()),
            Recipe::DoublePendulum => Ok(models::double_pendulum()),
            Recipe::UprightChain { lengths, masses } => {
                if lengths.is_empty() || lengths.len() != masses.len() {
                    return Err(ModelError::new_err(format!(
                        "upright_chain: lengths and masses must be non-empty and of one length, got {} and {}",
                        lengths.len(),
                        masses.len()
                    )));
                }
                models::upright_chain(lengths, masses).map_err(|e| building(e, false))
            }
            Recipe::RevoluteChain { n } => {
                if *n == 0 || *n > MAX_CHAIN {
                    return Err(ModelError::new_err(format!(
                        "revolute_chain: n must be in 1..={MAX_CHAIN}, got {n}"
                    )));
                }
                Ok(models::revolute_chain(*n))
            }
            Recipe::SagittalBiped => Ok(models::sagittal_biped()),
            Recipe::Built => Err(ModelError::new_err("a built model is made again from its description")),
        }
    }

    /// The recipe as plain Python data (a dict), for pickling.
    fn to_state<'py>(&self, py: Python<'py>, model: &Model) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("format", STATE_FORMAT)?;
        match self {
            Recipe::Urdf { text, options } => {
                d.set_item("kind", "urdf")?;
                d.set_item("text", text)?;
                match &options.plane {
                    PlaneChoice::Auto => d.set_item("plane", "auto")?,
                    PlaneChoice::Xz => d.set_item("plane", "xz")?,
                    PlaneChoice::Xy => d.set_item("plane", "xy")?,
                    PlaneChoice::Yz => d.set_item("plane", "yz")?,
                    PlaneChoice::Normal(n) => d.set_item("plane", PyTuple::new(py, *n)?)?,
                }
                d.set_item("lock", PyList::new(py, options.locks.iter().map(|(j, v)| (j.as_str(), *v)))?)?;
                d.set_item("lock_nonplanar", options.lock_nonplanar)?;
                d.set_item("floating", options.floating)?;
            }
            Recipe::TriplePendulum => d.set_item("kind", "triple_pendulum")?,
            Recipe::DoublePendulum => d.set_item("kind", "double_pendulum")?,
            Recipe::UprightChain { lengths, masses } => {
                d.set_item("kind", "upright_chain")?;
                d.set_item("lengths", lengths.clone())?;
                d.set_item("masses", masses.clone())?;
            }
            Recipe::RevoluteChain { n } => {
                d.set_item("kind", "revolute_chain")?;
                d.set_item("n", n)?;
            }
            Recipe::SagittalBiped => d.set_item("kind", "sagittal_biped")?,
            Recipe::Built => {
                d.set_item("kind", "description")?;
                crate::description::write(model, &d)?;
            }
        }
        Ok(d)
    }

    /// The recipe back from the dict of [`Recipe::to_state`].
    fn from_state(state: &Bound<'_, PyDict>) -> PyResult<Recipe> {
        let bad =
            |what: String| ModelError::new_err(format!("cannot restore a Model from this state: {what}"));
        let get = |key: &str| item(state, key).and_then(|v| v.ok_or_else(|| bad(format!("no `{key}`"))));
        let format: u32 = get("format")?.extract().map_err(|_| bad("`format` is not an integer".into()))?;
        if format != STATE_FORMAT {
            return Err(bad(format!("format {format}, this version reads format {STATE_FORMAT}")));
        }
        let kind: String = get("kind")?.extract().map_err(|_| bad("`kind` is not a string".into()))?;
        let field = |key: &str| bad(format!("`{key}` has the wrong type"));
        Ok(match kind.as_str() {
            "urdf" => Recipe::Urdf {
                text: get("text")?.extract().map_err(|_| field("text"))?,
                options: UrdfOptions {
                    plane: plane_choice(&get("plane")?)?,
                    locks: get("lock")?.extract().map_err(|_| field("lock"))?,
                    lock_nonplanar: get("lock_nonplanar")?.extract().map_err(|_| field("lock_nonplanar"))?,
                    floating: get("floating")?.extract().map_err(|_| field("floating"))?,
                },
            },
            "triple_pendulum" => Recipe::TriplePendulum,
            "double_pendulum" => Recipe::DoublePendulum,
            "upright_chain" => Recipe::UprightChain {
                lengths: get("lengths")?.extract().map_err(|_| field("lengths"))?,
                masses: get("masses")?.extract().map_err(|_| field("masses"))?,
            },
            "revolute_chain" => Recipe::RevoluteChain { n: get("n")?.extract().map_err(|_| field("n"))? },
            "sagittal_biped" => Recipe::SagittalBiped,
            other => return Err(bad(format!("unknown kind `{other}`"))),
        })
    }
}

/// Checks the state's `format` (the description's own reader checks the rest).
fn check_format(state: &Bound<'_, PyDict>) -> PyResult<()> {
    match item(state, "format")?.and_then(|f| f.extract::<u32>().ok()) {
        Some(STATE_FORMAT) => Ok(()),
        Some(other) => Err(ModelError::new_err(format!(
            "cannot restore a Model from this state: format {other}, this version reads format {STATE_FORMAT}"
        ))),
        None => Err(ModelError::new_err("cannot restore a Model from this state: no integer `format`")),
    }
}

/// The entry `key` of a dict, if any.
fn item<'py>(state: &Bound<'py, PyDict>, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    state.get_item(key)
}

/// The `plane` argument: `"auto"`, `"xz"`, `"xy"`, `"yz"`, `"a,b,c"`, or a normal of three numbers.
fn plane_choice(plane: &Bound<'_, PyAny>) -> PyResult<PlaneChoice> {
    if let Ok(text) = plane.extract::<String>() {
        return text
            .parse::<PlaneChoice>()
            .map_err(|reason| UrdfError::new_err(format!("invalid option plane: {reason}")));
    }
    if let Ok(n) = plane.extract::<[f64; 3]>() {
        return Ok(PlaneChoice::Normal(n));
    }
    Err(UrdfError::new_err(
        "invalid option plane: expected \"auto\", \"xz\", \"xy\", \"yz\" or a normal of three numbers",
    ))
}

/// The `lock` argument: `None`, a dict `{joint: value}`, or joint names (locked at 0).
fn locks(lock: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<(String, f64)>> {
    let Some(lock) = lock else { return Ok(Vec::new()) };
    if lock.is_none() {
        return Ok(Vec::new());
    }
    if let Ok(d) = lock.cast::<PyDict>() {
        return d
            .iter()
            .map(|(k, v)| Ok((k.extract::<String>()?, v.extract::<f64>()?)))
            .collect::<PyResult<Vec<_>>>()
            .map_err(|_| UrdfError::new_err("invalid option lock: a dict must map joint names to numbers"));
    }
    if lock.is_instance_of::<pyo3::types::PyString>() {
        return Err(UrdfError::new_err("invalid option lock: give a list of joint names, not one string"));
    }
    lock.extract::<Vec<String>>().map(|names| names.into_iter().map(|n| (n, 0.0)).collect()).map_err(|_| {
        UrdfError::new_err(
            "invalid option lock: expected None, a dict {joint: value} or a list of joint names",
        )
    })
}

/// An immutable planar kinematic tree (the engine's `Model`), shared by every `Data` made from
/// it. Make one with `Model.from_urdf`, `Model.from_urdf_string` or `planar.models`.
#[pyclass(module = "planar", name = "Model", frozen)]
pub(crate) struct PyModel {
    pub(crate) inner: Arc<Model>,
    recipe: Recipe,
}

impl PyModel {
    /// A model made in code (`ModelBuilder.build`, a ready-made linkage); it pickles as its
    /// description.
    pub(crate) fn built(model: Model) -> PyModel {
        PyModel { inner: Arc::new(model), recipe: Recipe::Built }
    }

    /// Makes the model of `recipe`.
    fn make(recipe: Recipe) -> PyResult<PyModel> {
        let model = recipe.build()?;
        Ok(PyModel { inner: Arc::new(model), recipe })
    }
}

#[pymethods]
impl PyModel {
    /// Loads a URDF file and reduces the robot to its plane.
    ///
    /// plane: "auto" (detected from the joint axes; None means the same), "xz", "xy", "yz", or
    /// a normal (three numbers, URDF world coordinates). lock: None, a dict {joint: value} or a list of joint
    /// names (locked at 0); locked joints become fixed. lock_nonplanar: lock every joint that
    /// does not move in the plane at 0 instead of failing. floating: give the root link a planar
    /// floating base (x, y, theta). Raises UrdfError (a ModelError) when the file cannot be
    /// read or reduced.
    #[staticmethod]
    #[pyo3(signature = (path, plane = None, lock = None, lock_nonplanar = false, floating = false))]
    fn from_urdf(
        path: PathBuf,
        plane: Option<&Bound<'_, PyAny>>,
        lock: Option<&Bound<'_, PyAny>>,
        lock_nonplanar: bool,
        floating: bool,
    ) -> PyResult<PyModel> {
        let options = options(plane, lock, lock_nonplanar, floating)?;
        let Some(path_text) = path.to_str() else {
            return Err(UrdfError::new_err(format!("{}: the path is not valid UTF-8", path.display())));
        };
        // the engine reads a string that starts with `<` as URDF text, not as a path
        let path_text = if path_text.trim_start_matches('\u{feff}').trim_start().starts_with('<') {
            format!("./{path_text}")
        } else {
            path_text.to_string()
        };
        let (model, _) = urdf::load(&path_text, &options.load_options()).map_err(|e| building(e, true))?;
        // the text for pickling, read after the engine's read (and its size cap) succeeded
        let text = std::fs::read_to_string(&path)
            .map_err(|e| UrdfError::new_err(format!("{}: {e}", path.display())))?;
        Ok(PyModel { inner: Arc::new(model), recipe: Recipe::Urdf { text, options } })
    }

    /// Loads a robot from URDF text (which starts with `<`); the options are those of
    /// `Model.from_urdf`.
    #[staticmethod]
    #[pyo3(signature = (text, plane = None, lock = None, lock_nonplanar = false, floating = false))]
    fn from_urdf_string(
        text: String,
        plane: Option<&Bound<'_, PyAny>>,
        lock: Option<&Bound<'_, PyAny>>,
        lock_nonplanar: bool,
        floating: bool,
    ) -> PyResult<PyModel> {
        if !text.trim_start_matches('\u{feff}').trim_start().starts_with('<') {
            return Err(UrdfError::new_err(
                "URDF text must start with `<` (for a file, use Model.from_urdf)",
            ));
        }
        let options = options(plane, lock, lock_nonplanar, floating)?;
        PyModel::make(Recipe::Urdf { text, options })
    }

    /// Number of degrees of freedom (the length of q, qd, qdd and tau).
    #[getter]
    fn nq(&self) -> usize {
        self.inner.nq()
    }

    /// Number of bodies, the fixed base included (nq + 1).
    #[getter]
    fn nb(&self) -> usize {
        self.inner.nb()
    }

    /// The joint names in the order of q.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joint_names_in_order().to_vec()
    }

    /// The body names, the fixed base ("world") first: the rows of `forward_kinematics`.
    #[getter]
    fn body_names(&self) -> Vec<String> {
        self.inner.body_names().to_vec()
    }

    /// The named frames (welded links included).
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.inner.frames().iter().map(|f| f.name.clone()).collect()
    }

    /// Each body's parent body, the base's (0) first.
    #[getter]
    fn parents(&self) -> Vec<usize> {
        self.inner.parents().to_vec()
    }

    /// Gravity acceleration in the plane, [gx, gy] (m/s^2).
    #[getter]
    fn gravity(&self) -> [f64; 2] {
        self.inner.gravity()
    }

    /// Total mass of the moving bodies (kg).
    #[getter]
    fn total_mass(&self) -> f64 {
        self.inner.total_mass()
    }

    /// The index in q of a named joint; raises ModelError for an unknown name.
    fn joint_index(&self, name: &str) -> PyResult<usize> {
        self.inner.joint_index(name).map_err(to_py)
    }

    /// The same robot standing on the link `stance` (a body or a welded link): a new model on a
    /// passive revolute support joint ("support", first in q) at `contact`, a point in the
    /// link's planar coordinates; a floating base's joints are dropped. The balance plugin's
    /// way to put a legged robot on a point foot (the scenarios' `robot.stance`).
    #[pyo3(signature = (stance, contact = (0.0, 0.0)))]
    fn reroot(&self, stance: &str, contact: (f64, f64)) -> PyResult<PyModel> {
        let r = reroot::reroot(&self.inner, stance, [contact.0, contact.1], &Default::default())
            .map_err(to_py)?;
        Ok(PyModel::built(r.model))
    }

    /// A new Data: every buffer the algorithms write for this model, allocated once.
    fn data(&self) -> PyData {
        PyData { inner: Data::new(&self.inner), model: Arc::clone(&self.inner) }
    }

    fn __repr__(&self) -> String {
        format!("Model(nq={}, joints={:?})", self.inner.nq(), self.inner.joint_names_in_order())
    }

    /// Pickling: `(Model._from_state, (state,))` (a class method, which pickles by reference), where the state is the recipe as a dict
    /// ({"kind": "urdf", "text": ..., the options} or a ready-made model's name and arguments).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let py = slf.py();
        let restore = slf.get_type().getattr("_from_state")?;
        let this = slf.get();
        Ok((restore, (this.recipe.to_state(py, &this.inner)?,)))
    }

    /// Makes a model again from the state of `__reduce__`.
    #[classmethod]
    fn _from_state(_cls: &Bound<'_, PyType>, state: &Bound<'_, PyDict>) -> PyResult<PyModel> {
        if matches!(item(state, "kind")?, Some(k) if k.extract::<String>().is_ok_and(|k| k == "description"))
        {
            check_format(state)?;
            return Ok(PyModel::built(crate::description::read(state)?));
        }
        PyModel::make(Recipe::from_state(state)?)
    }
}

/// The options of `from_urdf` and `from_urdf_string`.
fn options(
    plane: Option<&Bound<'_, PyAny>>,
    lock: Option<&Bound<'_, PyAny>>,
    lock_nonplanar: bool,
    floating: bool,
) -> PyResult<UrdfOptions> {
    let plane = match plane {
        Some(p) if !p.is_none() => plane_choice(p)?,
        _ => PlaneChoice::Auto,
    };
    Ok(UrdfOptions { plane, locks: locks(lock)?, lock_nonplanar, floating })
}

/// The buffers the algorithms write for one model (the engine's `Data`), from `model.data()`.
/// A Data belongs to the model that made it; give it to the functions with that model.
#[pyclass(module = "planar", name = "Data")]
pub(crate) struct PyData {
    pub(crate) inner: Data,
    pub(crate) model: Arc<Model>,
}

#[pymethods]
impl PyData {
    fn __repr__(&self) -> String {
        format!("Data(nq={})", self.model.nq())
    }
}

/// The ready-made model functions, in the submodule `models`.
pub(crate) fn register_models(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(triple_pendulum, m)?)?;
    m.add_function(wrap_pyfunction!(double_pendulum, m)?)?;
    m.add_function(wrap_pyfunction!(upright_chain, m)?)?;
    m.add_function(wrap_pyfunction!(revolute_chain, m)?)?;
    m.add_function(wrap_pyfunction!(sagittal_biped, m)?)?;
    Ok(())
}

/// The triple pendulum of the paper's section 5: a 3R chain upright at q = 0, links 0.2, 0.25
/// and 0.35 m with point masses 0.7, 0.5 and 0.3 kg at their far ends; joints q1 (the passive
/// support), q2, q3; frame "tip".
#[pyfunction]
fn triple_pendulum() -> PyResult<PyModel> {
    PyModel::make(Recipe::TriplePendulum)
}

/// The double pendulum of the paper's sections 2-3: links 0.2 and 0.25 m, point masses 0.7 and
/// 0.8 kg at their far ends, upright at q = 0.
#[pyfunction]
fn double_pendulum() -> PyResult<PyModel> {
    PyModel::make(Recipe::DoublePendulum)
}

/// An upright chain of revolute joints on the fixed base: link i of length lengths[i] with a
/// point mass masses[i] at its far end, along +y at q = 0. Joints q1, q2, ...; frame "tip".
#[pyfunction]
fn upright_chain(lengths: Vec<f64>, masses: Vec<f64>) -> PyResult<PyModel> {
    PyModel::make(Recipe::UprightChain { lengths, masses })
}

/// A chain of n revolute joints with 0.3 m links along x at q = 0, 1 kg each with the centre
/// of mass mid-link and 0.01 kg m^2 about it; joints j1..jn (1 <= n <= 10000).
#[pyfunction]
fn revolute_chain(n: usize) -> PyResult<PyModel> {
    PyModel::make(Recipe::RevoluteChain { n })
}

/// A sagittal biped with 13 degrees of freedom: a planar floating torso (x, y, theta), two legs
/// (hip, knee, ankle) and two arms (shoulder, elbow).
#[pyfunction]
fn sagittal_biped() -> PyResult<PyModel> {
    PyModel::make(Recipe::SagittalBiped)
}

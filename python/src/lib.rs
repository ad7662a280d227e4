//! The native module `planar._planar`: the planar multibody engine from Python, with numpy
//! arrays in and out.
//!
//! Every function checks its arguments' shapes before it calls the engine, and every error of
//! the engine becomes a Python exception (`errors.rs`), so nothing panics across the boundary.
//! The Python package `planar` re-exports this module; its stubs are `planar/_planar.pyi`.

use pyo3::prelude::*;

mod algorithms;
mod arrays;
mod balance;
mod builder;
mod controller;
mod description;
mod errors;
mod loops;
mod model;
mod scenario;

/// The native part of the `planar` package; import `planar` instead.
#[pymodule]
fn _planar(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    errors::register(m)?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<model::PyData>()?;
    algorithms::register(m)?;
    balance::register(m)?;
    builder::register(m)?;
    loops::register(m)?;
    controller::register(m)?;
    scenario::register(m)?;
    let models = PyModule::new(py, "models")?;
    model::register_models(&models)?;
    loops::register_models(&models)?;
    m.add_submodule(&models)?;
    Ok(())
}

//! Running a scenario (the TOML of `scenarios/*.toml`, read by the root crate's parser) for
//! `planar.run_scenario`: the run as `planar simulate` does it, without its files.
//!
//! 1. parse and check the scenario (a file, with its relative paths taken from its directory,
//!    or TOML text, with them taken from the working directory);
//! 2. set up the experiment, which checks the robot, the support and every setting, and check
//!    that the trace kept in memory fits `output.max_trace_mb`;
//! 3. run it with the GIL released, looking for Ctrl-C every few thousand steps;
//! 4. return the name, the summary as the JSON text of `summary.json`, and the trace's columns.
//!
//! The `[output]` table is checked but writes nothing: the caller gets values, not files.

use crate::balance::balance_err;
use crate::errors::PlanarError;
use numpy::PyArray2;
use numpy::ndarray::Array2;
use planar::balance::experiment::{Experiment, TraceStore};
use planar::report::summary_text;
use planar::scenario::Scenario;
use pyo3::create_exception;
use pyo3::prelude::*;
use std::path::PathBuf;

create_exception!(
    planar,
    ScenarioError,
    PlanarError,
    "A scenario that cannot be read: its file, its TOML (the message has the line) or a value."
);

/// Adds the functions and the exception to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add_function(wrap_pyfunction!(_run_scenario_file, m)?)?;
    m.add_function(wrap_pyfunction!(_run_scenario_text, m)?)?;
    Ok(())
}

/// Steps between two looks for Ctrl-C (a look takes the GIL for a moment).
const SIGNAL_EVERY: usize = 4096;

/// What a run gives Python: the name, the summary's JSON text, the column names and the
/// columns as a (columns, rows) array.
type RunOutput<'py> = (String, String, Vec<String>, Bound<'py, PyArray2<f64>>);

/// Runs the scenario file at `path` (relative paths in it are taken from its directory).
#[pyfunction]
#[pyo3(signature = (path, trace = true))]
fn _run_scenario_file<'py>(py: Python<'py>, path: PathBuf, trace: bool) -> PyResult<RunOutput<'py>> {
    let scenario = Scenario::from_file(&path).map_err(|e| ScenarioError::new_err(e.to_string()))?;
    run(py, scenario, trace)
}

/// Runs the scenario in TOML `text` (relative paths in it are taken from the working
/// directory; errors name it `<string>`).
#[pyfunction]
#[pyo3(signature = (text, trace = true))]
fn _run_scenario_text<'py>(py: Python<'py>, text: &str, trace: bool) -> PyResult<RunOutput<'py>> {
    let scenario =
        Scenario::from_str_named(text, "<string>").map_err(|e| ScenarioError::new_err(e.to_string()))?;
    run(py, scenario, trace)
}

/// Steps 2-4.
fn run<'py>(py: Python<'py>, scenario: Scenario, trace: bool) -> PyResult<RunOutput<'py>> {
    // set up without a trace first: the cap is checked before the trace's memory is reserved
    let mut e = Experiment::with_store(scenario.spec.clone(), TraceStore::None).map_err(balance_err)?;
    if trace {
        let rows = e.steps() / scenario.spec.record_every.max(1) + 2;
        let mb = (rows * e.names().len() * 8) as f64 / 1e6;
        let cap = scenario.outputs.max_trace_mb;
        if mb > cap {
            return Err(ScenarioError::new_err(format!(
                "{}: the trace could take {mb:.1} MB ({} steps, {} columns), more than output.max_trace_mb = {cap}; record fewer rows (simulation.record_every), raise the cap, or run with trace=False",
                scenario.name,
                e.steps(),
                e.names().len()
            )));
        }
        e = Experiment::with_store(scenario.spec.clone(), TraceStore::Full).map_err(balance_err)?;
    }
    let record = py.detach(move || {
        let mut k = 0usize;
        while e.step() {
            k += 1;
            if k.is_multiple_of(SIGNAL_EVERY)
                && let Err(err) = Python::attach(|py| py.check_signals())
            {
                return Err(err);
            }
        }
        Ok(e.finish())
    })?;
    let summary = summary_text(&record.summary, &scenario.name);
    let t = &record.trace;
    let columns = Array2::from_shape_fn((t.columns.len(), t.len()), |(j, k)| t.columns[j][k]);
    Ok((scenario.name, summary, t.names.clone(), PyArray2::from_owned_array(py, columns)))
}

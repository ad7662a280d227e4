//! The algorithms on numpy arrays: one state per call (`crba`, `rnea`, `aba`, ...), and batches
//! of states over the rows of 2-D arrays (`crba_batch`, `rnea_batch`, `aba_batch`).
//!
//! A single call checks the shapes, runs the engine in the caller's `Data` and copies the result
//! into a new array: the output is its only allocation. A batch releases the GIL and spreads its
//! rows over rayon's threads in one contiguous block per thread, each with its own `Data`, and
//! writes every row straight into the output; its result equals the loop of single calls.

use crate::arrays::{rows, vector};
use crate::errors::{at_row, input, to_py};
use crate::model::{PyData, PyModel};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use planar_multibody::{Data, Error, ExternalForces, Model};
use pyo3::prelude::*;
use rayon::prelude::*;

/// Adds the functions to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(crba, m)?)?;
    m.add_function(wrap_pyfunction!(rnea, m)?)?;
    m.add_function(wrap_pyfunction!(aba, m)?)?;
    m.add_function(wrap_pyfunction!(bias_forces, m)?)?;
    m.add_function(wrap_pyfunction!(gravity_forces, m)?)?;
    m.add_function(wrap_pyfunction!(center_of_mass, m)?)?;
    m.add_function(wrap_pyfunction!(forward_kinematics, m)?)?;
    m.add_function(wrap_pyfunction!(frame_poses, m)?)?;
    m.add_function(wrap_pyfunction!(kinetic_energy, m)?)?;
    m.add_function(wrap_pyfunction!(potential_energy, m)?)?;
    m.add_function(wrap_pyfunction!(crba_batch, m)?)?;
    m.add_function(wrap_pyfunction!(rnea_batch, m)?)?;
    m.add_function(wrap_pyfunction!(aba_batch, m)?)?;
    Ok(())
}

/// The engine's model and the caller's data, after checking that the data is the model's.
fn engine<'a>(model: &'a PyModel, data: &'a mut PyData) -> PyResult<(&'a Model, &'a mut Data)> {
    if !std::sync::Arc::ptr_eq(&model.inner, &data.model) {
        return Err(input(
            "data: this Data was made by another model; make one with model.data()".to_string(),
        ));
    }
    Ok((&model.inner, &mut data.inner))
}

/// The joint-space inertia matrix H(q) (CRBA), shape (nq, nq).
#[pyfunction]
fn crba<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (model, data) = engine(model.get(), &mut data)?;
    let n = model.nq();
    let q = vector(q, "q", n)?;
    let h = planar_multibody::crba(model, data, q.slice()).map_err(to_py)?;
    // H is symmetric, both triangles written: its column-major storage is the row-major array
    let h = Array2::from_shape_vec((n, n), h.as_slice().to_vec()).map_err(|e| input(format!("crba: {e}")))?;
    Ok(h.into_pyarray(py))
}

/// Inverse dynamics (RNEA): the joint forces tau that give qdd at (q, qd) under gravity.
#[pyfunction]
fn rnea<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    qdd: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (model, data) = engine(model.get(), &mut data)?;
    let n = model.nq();
    let (q, qd, qdd) = (vector(q, "q", n)?, vector(qd, "qd", n)?, vector(qdd, "qdd", n)?);
    let tau = planar_multibody::rnea(model, data, q.slice(), qd.slice(), qdd.slice(), ExternalForces::None)
        .map_err(to_py)?;
    Ok(PyArray1::from_slice(py, tau.as_slice()))
}

/// Forward dynamics (ABA): the joint accelerations qdd at (q, qd) under the joint forces tau
/// and gravity.
#[pyfunction]
fn aba<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (model, data) = engine(model.get(), &mut data)?;
    let n = model.nq();
    let (q, qd, tau) = (vector(q, "q", n)?, vector(qd, "qd", n)?, vector(tau, "tau", n)?);
    let qdd = planar_multibody::aba(model, data, q.slice(), qd.slice(), tau.slice(), ExternalForces::None)
        .map_err(to_py)?;
    Ok(PyArray1::from_slice(py, qdd.as_slice()))
}

/// The bias forces C(q, qd) (Coriolis, centrifugal and gravity), so that H qdd + C = tau.
#[pyfunction]
fn bias_forces<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (model, data) = engine(model.get(), &mut data)?;
    let n = model.nq();
    let (q, qd) = (vector(q, "q", n)?, vector(qd, "qd", n)?);
    let c = planar_multibody::bias_forces(model, data, q.slice(), qd.slice(), ExternalForces::None)
        .map_err(to_py)?;
    Ok(PyArray1::from_slice(py, c.as_slice()))
}

/// The gravity forces G(q): the joint forces that hold the model still at q.
#[pyfunction]
fn gravity_forces<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (model, data) = engine(model.get(), &mut data)?;
    let q = vector(q, "q", model.nq())?;
    let g = planar_multibody::gravity_torques(model, data, q.slice()).map_err(to_py)?;
    Ok(PyArray1::from_slice(py, g.as_slice()))
}

/// The centre of mass [x, y] in world coordinates at q.
#[pyfunction]
fn center_of_mass<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (model, data) = engine(model.get(), &mut data)?;
    let q = vector(q, "q", model.nq())?;
    let com = planar_multibody::center_of_mass(model, data, q.slice()).map_err(to_py)?;
    Ok(PyArray1::from_slice(py, &com))
}

/// The pose of every body at q, shape (nb, 3): per row [angle, x, y], the body's orientation
/// and its origin in world coordinates, in the order of `model.body_names` (row 0 is the fixed
/// base).
#[pyfunction]
fn forward_kinematics<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (model, data) = engine(model.get(), &mut data)?;
    let q = vector(q, "q", model.nq())?;
    planar_multibody::forward_kinematics(model, data, q.slice()).map_err(to_py)?;
    let x = data.x_world();
    let poses = Array2::from_shape_fn((x.len(), 3), |(i, k)| match k {
        0 => x[i].angle(),
        1 => x[i].r[0],
        _ => x[i].r[1],
    });
    Ok(poses.into_pyarray(py))
}

/// The pose of every named frame at q, shape (n_frames, 3): per row [angle, x, y] in world
/// coordinates, in the order of `model.frame_names` (welded links, URDF frames, frames added
/// with `ModelBuilder.add_frame`).
#[pyfunction]
fn frame_poses<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (model, data) = engine(model.get(), &mut data)?;
    let q = vector(q, "q", model.nq())?;
    planar_multibody::forward_kinematics(model, data, q.slice()).map_err(to_py)?;
    let n = model.frames().len();
    let mut poses = Array2::zeros((n, 3));
    for k in 0..n {
        let ([x, y], angle) = planar_multibody::frame_pose(model, data, k);
        (poses[(k, 0)], poses[(k, 1)], poses[(k, 2)]) = (angle, x, y);
    }
    Ok(poses.into_pyarray(py))
}

/// The kinetic energy at (q, qd), joint armature included (J).
#[pyfunction]
fn kinetic_energy<'py>(
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
) -> PyResult<f64> {
    let (model, data) = engine(model.get(), &mut data)?;
    let n = model.nq();
    let (q, qd) = (vector(q, "q", n)?, vector(qd, "qd", n)?);
    planar_multibody::kinetic_energy(model, data, q.slice(), qd.slice()).map_err(to_py)
}

/// The potential energy of gravity at q, zero at the world origin (J).
#[pyfunction]
fn potential_energy<'py>(
    model: &Bound<'py, PyModel>,
    mut data: PyRefMut<'py, PyData>,
    q: &Bound<'py, PyAny>,
) -> PyResult<f64> {
    let (model, data) = engine(model.get(), &mut data)?;
    let q = vector(q, "q", model.nq())?;
    planar_multibody::potential_energy(model, data, q.slice()).map_err(to_py)
}

/// Runs `row` for rows `0..n_rows` on rayon's threads, one contiguous block of rows per thread
/// with its own `Data`, each row writing its `width` outputs; returns the outputs, or the error
/// of the lowest failing row.
fn batch<F>(model: &Model, n_rows: usize, width: usize, row: F) -> Result<Vec<f64>, (usize, Error)>
where
    F: Fn(&Model, &mut Data, usize, &mut [f64]) -> Result<(), Error> + Sync,
{
    let mut out = vec![0.0; n_rows * width];
    if out.is_empty() {
        return Ok(out);
    }
    let per_block = n_rows.div_ceil(rayon::current_num_threads().max(1));
    let first_error = out
        .par_chunks_mut(per_block * width)
        .enumerate()
        .filter_map(|(block, chunk)| {
            let mut data = Data::new(model);
            for (k, row_out) in chunk.chunks_mut(width).enumerate() {
                let r = block * per_block + k;
                if let Err(e) = row(model, &mut data, r, row_out) {
                    return Some((r, e));
                }
            }
            None
        })
        .min_by_key(|(r, _)| *r);
    match first_error {
        Some(e) => Err(e),
        None => Ok(out),
    }
}

/// `crba` for every row of Q (shape (N, nq)): H for each, shape (N, nq, nq).
#[pyfunction]
// the batch arguments are matrices, named in upper case as in the formulas
#[allow(non_snake_case)]
fn crba_batch<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    Q: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let model = &*model.get().inner;
    let n = model.nq();
    let (n_rows, q) = rows(Q, "Q", None, n)?;
    let q = q.slice();
    let out = py
        .detach(|| {
            batch(model, n_rows, n * n, |model, data, r, out| {
                let h = planar_multibody::crba(model, data, &q[r * n..(r + 1) * n])?;
                // H is symmetric, both triangles written: its column-major storage is row-major
                out.copy_from_slice(h.as_slice());
                Ok(())
            })
        })
        .map_err(|(r, e)| at_row(r, e))?;
    let out = Array3::from_shape_vec((n_rows, n, n), out).map_err(|e| input(format!("crba_batch: {e}")))?;
    Ok(out.into_pyarray(py))
}

/// `rnea` for every row of Q, QD, QDD (each of shape (N, nq)): tau, shape (N, nq).
#[pyfunction]
// the batch arguments are matrices, named in upper case as in the formulas
#[allow(non_snake_case)]
fn rnea_batch<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    Q: &Bound<'py, PyAny>,
    QD: &Bound<'py, PyAny>,
    QDD: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    state_batch(
        py,
        model,
        [(Q, "Q"), (QD, "QD"), (QDD, "QDD")],
        "rnea_batch",
        |model, data, q, qd, qdd, out| {
            out.copy_from_slice(
                planar_multibody::rnea(model, data, q, qd, qdd, ExternalForces::None)?.as_slice(),
            );
            Ok(())
        },
    )
}

/// `aba` for every row of Q, QD, TAU (each of shape (N, nq)): qdd, shape (N, nq).
#[pyfunction]
// the batch arguments are matrices, named in upper case as in the formulas
#[allow(non_snake_case)]
fn aba_batch<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    Q: &Bound<'py, PyAny>,
    QD: &Bound<'py, PyAny>,
    TAU: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    state_batch(
        py,
        model,
        [(Q, "Q"), (QD, "QD"), (TAU, "TAU")],
        "aba_batch",
        |model, data, q, qd, tau, out| {
            out.copy_from_slice(
                planar_multibody::aba(model, data, q, qd, tau, ExternalForces::None)?.as_slice(),
            );
            Ok(())
        },
    )
}

/// One engine call per row of three (N, nq) arrays (named as the Python arguments), on all
/// cores without the GIL: `call` writes row r's nq results (what rnea_batch and aba_batch share).
fn state_batch<'py, F>(
    py: Python<'py>,
    model: &Bound<'py, PyModel>,
    args: [(&Bound<'py, PyAny>, &str); 3],
    what: &str,
    call: F,
) -> PyResult<Bound<'py, PyArray2<f64>>>
where
    F: Fn(&Model, &mut Data, &[f64], &[f64], &[f64], &mut [f64]) -> Result<(), Error> + Sync,
{
    let model = &*model.get().inner;
    let n = model.nq();
    let [(a, a_name), (b, b_name), (c, c_name)] = args;
    let (n_rows, a) = rows(a, a_name, None, n)?;
    let (_, b) = rows(b, b_name, Some(n_rows), n)?;
    let (_, c) = rows(c, c_name, Some(n_rows), n)?;
    let (a, b, c) = (a.slice(), b.slice(), c.slice());
    let out = py
        .detach(|| {
            batch(model, n_rows, n, |model, data, r, out| {
                let s = r * n..(r + 1) * n;
                call(model, data, &a[s.clone()], &b[s.clone()], &c[s], out)
            })
        })
        .map_err(|(r, e)| at_row(r, e))?;
    let out = Array2::from_shape_vec((n_rows, n), out).map_err(|e| input(format!("{what}: {e}")))?;
    Ok(out.into_pyarray(py))
}

//! Array arguments: anything numpy converts to float64 (arrays of any dtype and contiguity,
//! lists, tuples), checked against the shape the model needs, read in place when contiguous
//! and copied once otherwise.

use crate::errors::input;
use numpy::{AllowTypeChange, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// The values of an array argument in row-major order: the caller's buffer when it is
/// contiguous, else a copy.
pub(crate) enum Values<'py> {
    /// A C-contiguous float64 array, read in place.
    Borrowed(PyArrayLikeDyn<'py, f64, AllowTypeChange>),
    /// A copy of an array that was not contiguous.
    Owned(Vec<f64>),
}

impl Values<'_> {
    /// The entries in row-major order.
    pub(crate) fn slice(&self) -> &[f64] {
        match self {
            // C-contiguity was checked when the argument was taken, and a read-only borrow keeps it
            Values::Borrowed(a) => a.as_slice().unwrap_or(&[]),
            Values::Owned(v) => v,
        }
    }
}

/// A shape as Python prints it: `(3,)`, `(5, 3)`.
pub(crate) fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// `obj` as float64 values of shape `shape` (`None` for a free dimension); else an
/// `InputError` naming `name` and the expected shape. Returns the actual shape too.
fn take<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    shape: &[Option<usize>],
) -> PyResult<(Vec<usize>, Values<'py>)> {
    let expected = || {
        let dims: Vec<String> = shape
            .iter()
            .enumerate()
            .map(|(k, d)| {
                d.map_or_else(|| if k == 0 { "N".to_string() } else { "_".to_string() }, |d| d.to_string())
            })
            .collect();
        if dims.len() == 1 { format!("({},)", dims[0]) } else { format!("({})", dims.join(", ")) }
    };
    let array = obj.extract::<PyArrayLikeDyn<'py, f64, AllowTypeChange>>().map_err(|e| {
        input(format!(
            "{name}: expected a float64 array of shape {}, got {}: {e}",
            expected(),
            type_name(obj)
        ))
    })?;
    let actual = array.shape().to_vec();
    let fits =
        actual.len() == shape.len() && actual.iter().zip(shape).all(|(a, s)| s.is_none_or(|s| s == *a));
    if !fits {
        return Err(input(format!("{name}: expected shape {}, got {}", expected(), shape_text(&actual))));
    }
    // C order only: `as_slice` also accepts a Fortran-ordered array, whose rows are not contiguous
    let values = if array.is_c_contiguous() && array.as_slice().is_ok() {
        Values::Borrowed(array)
    } else {
        Values::Owned(array.as_array().iter().copied().collect())
    };
    Ok((actual, values))
}

/// The Python type name of `obj`, for messages.
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "an object".to_string())
}

/// A vector argument of length `n`.
pub(crate) fn vector<'py>(obj: &Bound<'py, PyAny>, name: &str, n: usize) -> PyResult<Values<'py>> {
    take(obj, name, &[Some(n)]).map(|(_, v)| v)
}

/// A batch argument: `rows` (any number when `None`) rows of length `n`; returns the rows and
/// the values.
pub(crate) fn rows<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    rows: Option<usize>,
    n: usize,
) -> PyResult<(usize, Values<'py>)> {
    take(obj, name, &[rows, Some(n)]).map(|(shape, v)| (shape[0], v))
}

//! The engine's errors as Python exceptions, all subclasses of `ValueError`:
//!
//! ```text
//! ValueError
//! └── PlanarError            anything the engine refuses
//!     ├── ModelError         building a model (names, inertias, massless subtrees, ...)
//!     │   └── UrdfError      anything that stops a URDF load (the file, its syntax, its plane, ...)
//!     ├── InputError         an argument (shape, non-finite entry, data of another model)
//!     ├── DynamicsError      a singular inertia matrix, a diverged simulation, a limit stop
//!     ├── LoopError          kinematic loops (not closed, redundant, singular, violated)
//!     └── BalanceError       the balance plugin's support, mapping or gains (`balance.rs`)
//! ```
//!
//! The message is the engine's own (its `Display`), so Python and Rust users read the same text.

use planar_multibody::Error;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(planar, PlanarError, PyValueError, "Anything the planar engine refuses.");
create_exception!(planar, ModelError, PlanarError, "A model that cannot be built.");
create_exception!(
    planar,
    UrdfError,
    ModelError,
    "A URDF robot that cannot be loaded or reduced to its plane."
);
create_exception!(
    planar,
    InputError,
    PlanarError,
    "An argument of the wrong shape, with a non-finite entry, or of another model."
);
create_exception!(
    planar,
    DynamicsError,
    PlanarError,
    "A singular inertia matrix, a diverged simulation or an unresolved limit stop."
);
create_exception!(planar, LoopError, PlanarError, "A kinematic loop that cannot be closed or parametrised.");

/// Adds the exception classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PlanarError", py.get_type::<PlanarError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("UrdfError", py.get_type::<UrdfError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("DynamicsError", py.get_type::<DynamicsError>())?;
    m.add("LoopError", py.get_type::<LoopError>())?;
    Ok(())
}

/// The Python exception for an engine error, with the engine's message.
pub(crate) fn to_py(e: Error) -> PyErr {
    let message = e.to_string();
    exception(&e, message)
}

/// The Python exception for an error at one row of a batch: the row first, then the message.
pub(crate) fn at_row(row: usize, e: Error) -> PyErr {
    let message = format!("row {row}: {e}");
    exception(&e, message)
}

/// The exception for an error while building a model: a URDF load raises
/// `UrdfError` whatever went wrong, a ready-made model `ModelError`, so that one `except`
/// catches every failure of the constructor.
pub(crate) fn building(e: Error, urdf: bool) -> PyErr {
    let message = e.to_string();
    if urdf { UrdfError::new_err(message) } else { ModelError::new_err(message) }
}

/// An `InputError` with this message (the bindings' own checks of shapes and arguments).
pub(crate) fn input(message: String) -> PyErr {
    InputError::new_err(message)
}

/// The exception class of each engine error, with `message`.
fn exception(e: &Error, message: String) -> PyErr {
    use Error::*;
    match e {
        UnknownParent { .. }
        | DuplicateName { .. }
        | UnknownName { .. }
        | InvalidInertia { .. }
        | ZeroMassSubtree { .. }
        | ZeroMassSubtrees { .. }
        | InvalidJoint { .. }
        | InvalidFrame { .. } => ModelError::new_err(message),
        // the only file the bindings read is a URDF, so an I/O error is the URDF's
        NotPlanar { .. }
        | UrdfSyntax { .. }
        | UrdfXacro { .. }
        | UrdfLink { .. }
        | UrdfJoint { .. }
        | UrdfTree { .. }
        | UrdfLimit { .. }
        | UrdfMasslessSubtrees { .. }
        | InvalidOption { .. }
        | Io { .. } => UrdfError::new_err(message),
        NonFinite { .. }
        | SizeMismatch { .. }
        | IndexOutOfRange { .. }
        | NonPositiveStep { .. }
        | StalePoses { .. }
        | OutsideLimits { .. } => InputError::new_err(message),
        SingularInertia { .. } | Diverged { .. } | LimitStop { .. } => DynamicsError::new_err(message),
        LoopNotClosed { .. }
        | RedundantConstraints { .. }
        | SingularConfiguration { .. }
        | ConstraintViolated { .. } => LoopError::new_err(message),
        // the engine's error type is non-exhaustive: a variant added later is still a PlanarError
        _ => PlanarError::new_err(message),
    }
}

//! The library's errors as Python exceptions, and the guard that keeps a Rust panic from
//! reaching Python as `PanicException`.

use dpd_core::DpdError;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::panic::{AssertUnwindSafe, catch_unwind};

pyo3::create_exception!(
    dpd_core,
    SceneError,
    PyValueError,
    "A scene (TOML text, file or dict) that is not valid: a syntax error, an unknown key, a \
     value of the wrong type or out of range. A ValueError; `path`, `line` (0 when it cannot \
     be told) and `key` (dotted, `bodies.stiffness`) say where."
);

pyo3::create_exception!(
    dpd_core,
    UnstableError,
    PyRuntimeError,
    "The run went numerically unstable (a non-finite state, a particle moving more than the \
     step limit, a temperature runaway) and stopped before writing garbage."
);

/// The Python exception of a library error: `ValueError` for a bad value or a bad file
/// (the message names the parameter or the file), `OSError` for the operating system's
/// refusal, [`SceneError`] (a `ValueError`) for a bad scene, [`UnstableError`] for a blow-up.
pub fn to_py(e: DpdError) -> PyErr {
    let message = e.to_string();
    match e {
        DpdError::Io { .. } => PyOSError::new_err(message),
        DpdError::SceneFile {
            path, line, key, ..
        } => Python::attach(|py| {
            let err = SceneError::new_err(message);
            let value = err.value(py);
            let _ = value.setattr("path", path);
            let _ = value.setattr("line", line);
            let _ = value.setattr("key", key);
            err
        }),
        DpdError::Unstable { .. } => UnstableError::new_err(message),
        DpdError::Interrupted { .. } => PyKeyboardInterrupt::new_err(message),
        DpdError::Remote { .. } => PyRuntimeError::new_err(message),
        // a bad value (the message names it) or a bad file (the message names the file)
        _ => PyValueError::new_err(message),
    }
}

/// `Result<T, DpdError>` into `PyResult<T>`.
pub trait OrPy<T> {
    /// The value, or the error as its Python exception.
    fn py(self) -> PyResult<T>;
}

impl<T> OrPy<T> for dpd_core::Result<T> {
    fn py(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}

/// A `ValueError` naming `name`.
pub fn value_error(name: &str, what: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("invalid parameter `{name}`: {what}"))
}

/// The text of a panic's payload.
pub fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".into()
    }
}

/// The `RuntimeError` of a panic.
pub fn panic_error(payload: &(dyn std::any::Any + Send)) -> PyErr {
    PyRuntimeError::new_err(format!(
        "internal error in dpd-core (a Rust panic: {}); the simulation may be inconsistent, \
         please report it",
        panic_text(payload)
    ))
}

/// Run `f`, turning a panic inside it into a `RuntimeError` (every entry point from Python
/// goes through this, so no `PanicException` reaches Python).
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => Err(panic_error(&*payload)),
    }
}

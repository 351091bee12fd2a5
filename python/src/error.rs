//! `formcage.Error`: the one exception the package raises for anything it refuses or fails
//! at, a bad argument's type included.
//!
//! It subclasses both `ValueError` and `TypeError` (as numpy's `AxisError` subclasses
//! `ValueError` and `IndexError`): code that caught the ValueError of a bad value, or the
//! TypeError that a wrong type raised in Python's own conversions (and in this package
//! before every argument was checked here), keeps working, and `except formcage.Error`
//! catches both. Python's own TypeErrors about the call itself (a missing argument, an
//! unknown keyword) are not this package's and stay TypeError.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

use crate::args;

const DOC: &str = "Anything formcage refuses or fails at: a bad argument (its type, range or \
    choice; the message names the parameter), a bad polygon, gripper, grid or file. The \
    message is the command line's one-line error, with flags spelt as this package's \
    keywords. A subclass of both ValueError and TypeError.";

static ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// The class `formcage.Error(ValueError, TypeError)`, made once per interpreter.
pub(crate) fn error_type(py: Python<'_>) -> PyResult<&Bound<'_, PyType>> {
    ERROR
        .get_or_try_init(py, || {
            let bases = PyTuple::new(
                py,
                [py.get_type::<PyValueError>(), py.get_type::<PyTypeError>()],
            )?;
            let dict = PyDict::new(py);
            dict.set_item("__module__", "formcage")?;
            dict.set_item("__doc__", DOC)?;
            let ty = py
                .get_type::<PyType>()
                .call1(("Error", bases, dict))?
                .cast_into::<PyType>()?;
            Ok(ty.unbind())
        })
        .map(|t| t.bind(py))
}

/// `formcage.Error(message)`. (Called with the GIL held, as every caller here is; `attach`
/// only borrows it.)
pub(crate) fn invalid(msg: impl Into<String>) -> PyErr {
    let msg = msg.into();
    Python::attach(|py| match error_type(py) {
        Ok(ty) => PyErr::from_type(ty.clone(), msg),
        Err(e) => e,
    })
}

/// A library error as `formcage.Error`, its message with the command line's flags spelt
/// as this package's keywords.
pub(crate) fn lib_err(e: formcage::Error) -> PyErr {
    invalid(args::for_python(&e.to_string()))
}

/// A library error reading the file given for the parameter `name`: one that could not be
/// opened or read (`Error::Io`: missing, a folder, no permission) names the parameter
/// first (`gripper: g.toml: No such file or directory`); a file read but refused (not a
/// part, an invalid polygon) is the CLI's message, which names the file.
pub(crate) fn file_err(name: &str) -> impl Fn(formcage::Error) -> PyErr + '_ {
    move |e| match e {
        formcage::Error::Io { .. } => {
            invalid(format!("{name}: {}", args::for_python(&e.to_string())))
        }
        e => lib_err(e),
    }
}

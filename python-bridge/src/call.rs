//! [`call_json`]: one call of a Python function whose result is plain data, for what praxis reads from a user's
//! Python install once per run (EmbodiedBench's prompts, examples and schemas).

use pyo3::prelude::*;

use crate::py_env::put_packages_on_path;

/// Why a call failed; each names the function and the fix.
#[derive(Debug, thiserror::Error)]
pub enum CallError {
    /// The module could not be imported, or the function raised.
    #[error("{module}.{function}(): {traceback}\nfix: {fix}")]
    Python {
        /// The module.
        module: String,
        /// The function.
        function: String,
        /// The Python error with its traceback.
        traceback: String,
        /// What to do.
        fix: String,
    },
    /// What it returned is not JSON.
    #[error("{module}.{function}() returned what is not JSON: {reason}")]
    NotJson {
        /// The module.
        module: String,
        /// The function.
        function: String,
        /// The parser's message.
        reason: String,
    },
}

/// The fix for a module that cannot be imported or a constructor that raises.
const INSTALL_FIX: &str =
    "install the package it imports into the Python praxis embeds (PRAXIS_VENV), or fix the error above";

/// `e`, raised by `module.function`, with its traceback and `fix`.
fn python_error(py: Python<'_>, module: &str, function: &str, e: PyErr, fix: &str) -> CallError {
    CallError::Python {
        module: module.to_string(),
        function: function.to_string(),
        traceback: crate::convert::py_error(py, module, function, e).to_string(),
        fix: fix.to_string(),
    }
}

/// What `module.function` returned, through `json.dumps`.
fn returned_json(
    py: Python<'_>,
    value: Bound<'_, PyAny>,
    module: &str,
    function: &str,
) -> Result<serde_json::Value, CallError> {
    let text: String =
        py.import("json").and_then(|json| json.getattr("dumps")?.call1((value,))?.extract()).map_err(|e| {
            python_error(py, module, function, e, "it must return plain data (dicts, lists, strings, numbers)")
        })?;
    serde_json::from_str(&text).map_err(|e| CallError::NotJson {
        module: module.to_string(),
        function: function.to_string(),
        reason: e.to_string(),
    })
}

/// Calls `module.function()` in the embedded interpreter (the venv's packages and `praxis_sims` on its path) and
/// returns its result through `json.dumps`.
pub fn call_json(module: &str, function: &str) -> Result<serde_json::Value, CallError> {
    Python::attach(|py| {
        let fail = |e: PyErr, fix: &str| python_error(py, module, function, e, fix);
        put_packages_on_path(py).map_err(|e| fail(e, "the embedded Python could not be configured"))?;
        let imported = py.import(module).map_err(|e| fail(e, INSTALL_FIX))?;
        let value = imported.getattr(function).and_then(|f| f.call0()).map_err(|e| fail(e, "see the traceback"))?;
        returned_json(py, value, module, function)
    })
}

/// A Python object made once and called by method from any thread, each call taking the GIL for its length:
/// for helpers that answer quickly from plain data (EmbodiedBench's planner text), not for simulators, which live
/// on threads of their own ([`crate::PyEnv`]).
#[derive(Debug)]
pub struct PyService {
    object: Py<PyAny>,
    name: String,
}

impl PyService {
    /// Constructs `module.class(**kwargs)`; `kwargs` is a JSON object.
    pub fn start(module: &str, class: &str, kwargs: &serde_json::Value) -> Result<Self, CallError> {
        Python::attach(|py| {
            let fail = |e: PyErr, fix: &str| python_error(py, module, class, e, fix);
            put_packages_on_path(py).map_err(|e| fail(e, "the embedded Python could not be configured"))?;
            let kwargs = crate::convert::to_python(py, kwargs)
                .and_then(|k| k.cast_into::<pyo3::types::PyDict>().map_err(PyErr::from))
                .map_err(|e| fail(e, "the arguments must be a JSON object"))?;
            let object = py
                .import(module)
                .and_then(|m| m.getattr(class))
                .and_then(|c| c.call((), Some(&kwargs)))
                .map_err(|e| fail(e, INSTALL_FIX))?;
            Ok(Self { object: object.unbind(), name: format!("{module}.{class}") })
        })
    }

    /// Calls `method(*args)` (`args`: a JSON array) and returns its result through `json.dumps`.
    pub fn call(&self, method: &str, args: &serde_json::Value) -> Result<serde_json::Value, CallError> {
        Python::attach(|py| {
            let fail = |e: PyErr, fix: &str| python_error(py, &self.name, method, e, fix);
            let args = crate::convert::to_python(py, args)
                .and_then(|a| a.cast_into::<pyo3::types::PyList>().map_err(PyErr::from))
                .map_err(|e| fail(e, "the arguments must be a JSON array"))?;
            let value = pyo3::types::PyTuple::new(py, args.iter())
                .and_then(|args| self.object.bind(py).call_method1(method, args))
                .map_err(|e| fail(e, "see the traceback"))?;
            returned_json(py, value, &self.name, method)
        })
    }
}

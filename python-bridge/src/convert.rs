//! Values across the boundary: tasks and actions go in as plain dicts, observations come back as one buffer copy,
//! world states come back as JSON. Python exceptions become env errors here, in one function.

use praxis_envs::{Action, EnvError, Frame, Observation, Task, WorldState};
use pyo3::buffer::PyBuffer;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// A Python exception as an env error, with its formatted traceback.
pub fn py_error(py: Python<'_>, backend: &str, context: &str, err: PyErr) -> EnvError {
    let traceback = py
        .import("traceback")
        .and_then(|tb| tb.call_method1("format_exception", (err.clone_ref(py),)))
        .and_then(|lines| lines.extract::<Vec<String>>())
        .map(|lines| lines.concat())
        .unwrap_or_else(|_| err.to_string());
    EnvError::Backend { backend: backend.to_string(), message: format!("{context}: {}", traceback.trim_end()) }
}

/// A JSON value as the equivalent Python object (through `json.loads`, so every JSON type maps the standard way).
pub fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("serialising for Python: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// The task as the dict `reset` receives: `{"id", "instruction", "scene"}`.
pub fn task_dict<'py>(py: Python<'py>, task: &Task) -> PyResult<Bound<'py, PyAny>> {
    to_python(py, task)
}

/// The action as the dict `step` receives, e.g. `{"name": "navigate", "direction": "forward", "steps": 2}`.
pub fn action_dict<'py>(py: Python<'py>, action: &Action) -> PyResult<Bound<'py, PyAny>> {
    to_python(py, action)
}

/// Reads `obs = {"rgb": HxWx3 uint8 array, "text": optional str}`; the pixels are copied once, from the array's
/// buffer into the frame.
pub(crate) fn observation(obs: &Bound<'_, PyAny>, step_index: u32) -> Result<Observation, String> {
    let py = obs.py();
    let dict = obs.cast::<PyDict>().map_err(|_| "obs must be a dict with \"rgb\" (and optionally \"text\")")?;
    let rgb = dict.get_item("rgb").map_err(|e| e.to_string())?.ok_or("obs has no \"rgb\" entry")?;
    let buffer = PyBuffer::<u8>::get(&rgb).or_else(|_| {
        // Not a uint8 buffer as it stands (a list, a strided view, another dtype): let numpy make one.
        let array = py
            .import("numpy")
            .and_then(|np| np.call_method1("ascontiguousarray", (&rgb, "uint8")))
            .map_err(|e| format!("obs[\"rgb\"] is not an HxWx3 uint8 array: {e}"))?;
        PyBuffer::<u8>::get(&array).map_err(|e| format!("obs[\"rgb\"] is not an HxWx3 uint8 array: {e}"))
    })?;
    let shape = buffer.shape();
    if shape.len() != 3 || shape[2] != 3 {
        return Err(format!("obs[\"rgb\"] has shape {shape:?}; it must be (height, width, 3)"));
    }
    let (height, width) = (shape[0] as u32, shape[1] as u32);
    let rgb = if buffer.is_c_contiguous() {
        buffer.to_vec(py).map_err(|e| e.to_string())?
    } else {
        let array = py
            .import("numpy")
            .and_then(|np| np.call_method1("ascontiguousarray", (&rgb,)))
            .map_err(|e| e.to_string())?;
        PyBuffer::<u8>::get(&array).and_then(|b| b.to_vec(py)).map_err(|e| e.to_string())?
    };
    let text = match dict.get_item("text").map_err(|e| e.to_string())? {
        Some(t) if !t.is_none() => Some(t.extract::<String>().map_err(|_| "obs[\"text\"] must be a str or None")?),
        _ => None,
    };
    Ok(Observation { frame: Frame::new(width, height, rgb), text, step_index })
}

/// What `step` returned, read.
pub struct StepInfo {
    /// The observation.
    pub observation: Observation,
    /// `info["valid"]`.
    pub valid: bool,
    /// `info["reason"]`.
    pub reason: Option<String>,
    /// `info["done"]`.
    pub done: bool,
    /// `info["feedback"]`: a skill's outcome in the backend's own words, shown to the model as it is.
    pub feedback: Option<String>,
    /// `info["target"]`: the object id an `interact_pixel` resolved to, when the backend says.
    pub target: Option<String>,
}

/// Reads `step`'s `(obs, info)`, where `info = {"valid": bool, "reason": str | None, "done": bool}` and, from an
/// env that runs skills, `"feedback": str | None`; an env may add `"target": str | None`, the object an
/// `interact_pixel` resolved to.
pub(crate) fn step_result(result: &Bound<'_, PyAny>, step_index: u32) -> Result<StepInfo, String> {
    let pair = result.cast::<PyTuple>().map_err(|_| "step must return a tuple (obs, info)")?;
    if pair.len() != 2 {
        return Err(format!("step returned a {}-tuple; it must return (obs, info)", pair.len()));
    }
    let observation = observation(&pair.get_item(0).map_err(|e| e.to_string())?, step_index)?;
    let info = pair.get_item(1).map_err(|e| e.to_string())?;
    let info = info.cast::<PyDict>().map_err(|_| "info must be a dict with \"valid\", \"reason\", \"done\"")?;
    let get_bool = |key: &str, default: bool| -> Result<bool, String> {
        match info.get_item(key).map_err(|e| e.to_string())? {
            Some(v) if !v.is_none() => v.extract::<bool>().map_err(|_| format!("info[\"{key}\"] must be a bool")),
            _ => Ok(default),
        }
    };
    let get_text = |key: &str| -> Result<Option<String>, String> {
        match info.get_item(key).map_err(|e| e.to_string())? {
            Some(r) if !r.is_none() => {
                r.extract::<String>().map(Some).map_err(|_| format!("info[\"{key}\"] must be a str or None"))
            }
            _ => Ok(None),
        }
    };
    Ok(StepInfo {
        observation,
        valid: get_bool("valid", true)?,
        done: get_bool("done", false)?,
        reason: get_text("reason")?,
        feedback: get_text("feedback")?,
        target: get_text("target")?,
    })
}

/// Reads `world_state()`'s dict (through `json.dumps`) as the typed world state the predicates read.
pub(crate) fn world_state(py: Python<'_>, value: &Bound<'_, PyAny>) -> Result<WorldState, String> {
    let text: String = py
        .import("json")
        .and_then(|json| json.call_method1("dumps", (value,)))
        .and_then(|t| t.extract())
        .map_err(|e| format!("world_state() must return JSON-serialisable data (plain floats, not numpy): {e}"))?;
    serde_json::from_str(&text).map_err(|e| format!("world_state() does not match the WorldState schema: {e}"))
}

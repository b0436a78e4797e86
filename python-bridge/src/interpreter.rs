//! `--env-python`: a backend's packages from another Python's environment (a conda env, a venv), imported by the
//! interpreter praxis embeds.
//!
//! A praxis build embeds one libpython: pyo3 compiles against that version's ABI, so the interpreter itself cannot
//! be swapped at run time. What can be is where imports come from: the other Python's `sys.path` (its
//! site-packages, its `.pth` entries) goes in front of the project's venv. That works when the other Python is the
//! same minor version as the embedded one (a C extension built for CPython 3.11 loads in any CPython 3.11). For
//! another version praxis refuses with the fix: a praxis built against that Python, given to the run as its env
//! worker (`--env-worker-exe`), so one run's main process and its workers embed different Pythons.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use pyo3::prelude::*;

/// The import paths taken from `--env-python`, once set.
static PATHS: OnceLock<Vec<PathBuf>> = OnceLock::new();

/// What the other Python reports of itself.
const PROBE: &str = r#"
import json, sys, sysconfig
std = [sysconfig.get_paths()[k] for k in ("stdlib", "platstdlib")]
def own(p):
    return "site-packages" in p or "dist-packages" in p or not any(p == s or p.startswith(s + "/") for s in std)
print(json.dumps({"version": list(sys.version_info[:2]), "paths": [p for p in sys.path if p and own(p) and not p.endswith(".zip")]}))
"#;

/// Why `--env-python` cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum InterpreterError {
    /// It could not be run.
    #[error(
        "the env Python {python}: could not run it ({source}); give the path of the environment's python executable (its bin/python)"
    )]
    Run {
        /// The path given.
        python: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// It ran but did not answer.
    #[error("the env Python {python}: it did not answer as a Python does ({message})")]
    Answer {
        /// The path given.
        python: PathBuf,
        /// What it said.
        message: String,
    },
    /// Another minor version than the embedded one.
    #[error(
        "the env Python {python} is Python {theirs}; this praxis embeds Python {ours}, and one build embeds one \
         libpython (its ABI is compiled in)\nfix: install the backend's packages into a Python {ours} environment \
         and give its python, or build a praxis against that Python (PYO3_PYTHON={python} cargo build --release \
         --features python) and give that build as the env worker program (env_worker_exe), so the backend's workers embed it"
    )]
    Version {
        /// The path given.
        python: PathBuf,
        /// Its version.
        theirs: String,
        /// The embedded one.
        ours: String,
    },
}

#[derive(serde::Deserialize)]
struct Probe {
    version: (u8, u8),
    paths: Vec<PathBuf>,
}

/// Makes every Python env and service of this process import from `python`'s environment; the version must be
/// the embedded one's. Returns the paths put in front. A second call keeps the first's paths.
pub fn use_interpreter(python: &Path) -> Result<Vec<PathBuf>, InterpreterError> {
    let output = std::process::Command::new(python)
        .args(["-I", "-c", PROBE])
        .output()
        .map_err(|source| InterpreterError::Run { python: python.to_path_buf(), source })?;
    let answer = |message: String| InterpreterError::Answer { python: python.to_path_buf(), message };
    if !output.status.success() {
        return Err(answer(format!("{}: {}", output.status, String::from_utf8_lossy(&output.stderr).trim())));
    }
    let probe: Probe = serde_json::from_slice(&output.stdout)
        .map_err(|e| answer(format!("{e}: {:?}", String::from_utf8_lossy(&output.stdout))))?;
    let ours = Python::attach(|py| {
        let v = py.version_info();
        (v.major, v.minor)
    });
    if probe.version != ours {
        return Err(InterpreterError::Version {
            python: python.to_path_buf(),
            theirs: format!("{}.{}", probe.version.0, probe.version.1),
            ours: format!("{}.{}", ours.0, ours.1),
        });
    }
    Ok(PATHS.get_or_init(|| probe.paths).clone())
}

/// The paths `--env-python` set, if it was given.
pub(crate) fn interpreter_paths() -> Option<&'static [PathBuf]> {
    PATHS.get().map(Vec::as_slice)
}

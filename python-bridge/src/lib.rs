//! praxis-python: Python simulators as praxis envs. This is the only crate in the workspace that links pyo3.
//!
//! [`PyEnv`] implements [`praxis_envs::Env`] for any Python class that follows the protocol in
//! `python-bridge/README.md` (`reset(task, seed) -> obs`, `step(action) -> (obs, info)`, `world_state() -> dict`,
//! `close()`). Each instance lives on its own OS thread for its whole life: the GIL is taken on that thread and
//! nowhere else, and thread-bound resources (MuJoCo's EGL context) stay valid. The Rust side talks to it through a
//! channel. A Python exception becomes [`praxis_envs::EnvError::Backend`] carrying the traceback; start-up failures
//! (no module, MuJoCo without its GL library) are returned by [`PyEnv::start`] with the fix, within a timeout.
//!
//! The embedded interpreter sees the project's virtual environment (from `PRAXIS_VENV`, `VIRTUAL_ENV` or `.venv`)
//! and the bundled `praxis_sims` package (the MuJoCo house backend and the AI2-THOR adapter), or, given
//! [`use_interpreter`] (`--env-python`), another Python environment's packages instead of the venv's.

mod call;
mod convert;
mod interpreter;
mod py_env;
mod spec;
mod venv;

pub use call::{CallError, PyService, call_json};
pub use interpreter::{InterpreterError, use_interpreter};
pub use py_env::{PyEnv, StartError};
pub use spec::{EnvSpec, SpecError};
pub use venv::{bundled_python_dir, site_packages};

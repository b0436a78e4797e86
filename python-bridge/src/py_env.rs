//! [`PyEnv`]: a Python env on its own thread, behind a channel.

use std::sync::mpsc::{Receiver, Sender, channel};
use std::thread::JoinHandle;
use std::time::Duration;

use praxis_envs::{Action, Env, EnvError, Observation, Step, Task, WorldState};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert;
use crate::spec::EnvSpec;
use crate::venv::{bundled_python_dir, site_packages};

/// How long start-up (interpreter, imports, constructor) may take before it is reported as hung.
const START_TIMEOUT: Duration = Duration::from_secs(180);

/// Why a Python env could not start. Each says what to do.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The module or class could not be imported or constructed.
    #[error("starting the {backend} env ({module}.{class}): {message}\nfix: {fix}")]
    Python {
        /// Backend name.
        backend: String,
        /// Module.
        module: String,
        /// Class.
        class: String,
        /// The Python error and traceback.
        message: String,
        /// What to do about it.
        fix: String,
    },
    /// The env thread could not be spawned, or died before it was ready.
    #[error("starting the {backend} env: {message}")]
    Thread {
        /// Backend name.
        backend: String,
        /// What happened.
        message: String,
    },
    /// Start-up did not finish in time.
    #[error(
        "the {backend} env did not start within {secs} s (a GL driver waiting on a display?): set MUJOCO_GL=egl or osmesa, and check `python -c 'import {module}'` in the .venv"
    )]
    Timeout {
        /// Backend name.
        backend: String,
        /// Module.
        module: String,
        /// The timeout.
        secs: u64,
    },
}

enum Request {
    Reset(Task, u64),
    Step(Action),
    WorldState,
}

enum Reply {
    /// The first observation, and the episode's skill list for an env that runs skills.
    Observation(Observation, Option<Vec<String>>),
    Step(Step),
    World(WorldState),
}

/// A Python env (any class following the protocol in `python-bridge/README.md`) as a praxis [`Env`].
///
/// Threading: the Python object lives on one OS thread made by [`PyEnv::start`] and is only touched there, with
/// the GIL held only while a call runs (so several `PyEnv`s interleave). Calls block the caller until the Python
/// side answers; run them off async threads. Failure: a Python exception is an [`EnvError::Backend`] with the
/// traceback; the env stays usable if the Python object does. Dropping the `PyEnv` calls `close()` and joins.
pub struct PyEnv {
    name: String,
    requests: Option<Sender<Request>>,
    replies: Receiver<Result<Reply, EnvError>>,
    thread: Option<JoinHandle<()>>,
    step_index: u32,
    /// The class says `runs_skills = True`: it takes skill ids itself (an EmbodiedBench env).
    runs_skills: bool,
    /// The skill list of the episode the last reset started (envs that run skills).
    skill_names: Option<Vec<String>>,
}

impl PyEnv {
    /// Starts the env on its own thread and waits until it has been constructed (or failed, or timed out).
    pub fn start(spec: &EnvSpec) -> Result<Self, StartError> {
        let (request_tx, request_rx) = channel::<Request>();
        let (reply_tx, reply_rx) = channel::<Result<Reply, EnvError>>();
        let (ready_tx, ready_rx) = channel::<Result<bool, StartError>>();
        let thread_spec = spec.clone();
        let thread = std::thread::Builder::new()
            .name(format!("py-env-{}", spec.name))
            .spawn(move || serve(thread_spec, ready_tx, request_rx, reply_tx))
            .map_err(|e| StartError::Thread { backend: spec.name.clone(), message: e.to_string() })?;
        match ready_rx.recv_timeout(START_TIMEOUT) {
            Ok(Ok(runs_skills)) => Ok(Self {
                name: spec.name.clone(),
                requests: Some(request_tx),
                replies: reply_rx,
                thread: Some(thread),
                step_index: 0,
                runs_skills,
                skill_names: None,
            }),
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Err(StartError::Timeout {
                backend: spec.name.clone(),
                module: spec.module.clone(),
                secs: START_TIMEOUT.as_secs(),
            }),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => Err(StartError::Thread {
                backend: spec.name.clone(),
                message: "the env thread ended before it was ready (a crash in the interpreter?)".into(),
            }),
        }
    }

    fn call(&self, request: Request) -> Result<Reply, EnvError> {
        let gone =
            || EnvError::Backend { backend: self.name.clone(), message: "the Python env thread has ended".into() };
        self.requests.as_ref().ok_or_else(gone)?.send(request).map_err(|_| gone())?;
        self.replies.recv().map_err(|_| gone())?
    }

    fn unexpected(&self) -> EnvError {
        EnvError::Backend { backend: self.name.clone(), message: "the env thread answered the wrong request".into() }
    }
}

impl Env for PyEnv {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, task: &Task, seed: u64) -> Result<Observation, EnvError> {
        self.step_index = 0;
        self.skill_names = None;
        match self.call(Request::Reset(task.clone(), seed))? {
            Reply::Observation(o, names) => {
                self.skill_names = names;
                Ok(o)
            }
            _ => Err(self.unexpected()),
        }
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        match self.call(Request::Step(action.clone()))? {
            Reply::Step(s) => {
                self.step_index = s.observation.step_index;
                Ok(s)
            }
            _ => Err(self.unexpected()),
        }
    }

    fn world_state(&self) -> Result<WorldState, EnvError> {
        match self.call(Request::WorldState)? {
            Reply::World(w) => Ok(w),
            _ => Err(self.unexpected()),
        }
    }

    fn runs_skills(&self) -> bool {
        self.runs_skills
    }

    fn skill_names(&self) -> Option<Vec<String>> {
        self.skill_names.clone()
    }
}

impl Drop for PyEnv {
    fn drop(&mut self) {
        // Closing the channel ends the thread's loop; it then calls close() on the Python object.
        self.requests.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The env thread: start the object, then answer requests until the channel closes.
fn serve(
    spec: EnvSpec,
    ready: Sender<Result<bool, StartError>>,
    requests: Receiver<Request>,
    replies: Sender<Result<Reply, EnvError>>,
) {
    Python::attach(|py| {
        let env = match construct(py, &spec) {
            Ok(env) => env,
            Err(e) => {
                let _ = ready.send(Err(e));
                return;
            }
        };
        // An env that runs skills itself says so with a class attribute (see praxis_sims.protocol).
        let runs_skills = env.getattr("runs_skills").and_then(|v| v.extract::<bool>()).unwrap_or(false);
        let _ = ready.send(Ok(runs_skills));
        let mut state = Episode { steps: 0, over: false, reset: false, runs_skills };
        let mut requests = requests;
        loop {
            // Wait without the GIL, so other Python envs run meanwhile (the receiver moves through the closure:
            // it is Send but not Sync).
            let (next, back) = py.detach(move || (requests.recv(), requests));
            requests = back;
            let Ok(request) = next else { break };
            let reply = handle(py, &spec.name, &env, &mut state, request);
            if replies.send(reply).is_err() {
                break;
            }
        }
        if let Err(e) = env.call_method0("close") {
            tracing::warn!("{}", convert::py_error(py, &spec.name, "close()", e));
        }
    });
}

/// What the bridge itself enforces of the Env contract, whatever the Python class does.
struct Episode {
    steps: u32,
    over: bool,
    reset: bool,
    runs_skills: bool,
}

fn handle(
    py: Python<'_>,
    backend: &str,
    env: &Bound<'_, PyAny>,
    state: &mut Episode,
    request: Request,
) -> Result<Reply, EnvError> {
    let bad = |context: &str, message: String| EnvError::Backend {
        backend: backend.to_string(),
        message: format!("{context}: {message}"),
    };
    match request {
        Request::Reset(task, seed) => {
            let task_dict = convert::task_dict(py, &task).map_err(|e| convert::py_error(py, backend, "reset", e))?;
            let obs = env.call_method1("reset", (task_dict, seed)).map_err(|e| match is_invalid_task(py, &e) {
                Some(reason) => EnvError::InvalidTask { task_id: task.id.clone(), reason },
                None => convert::py_error(py, backend, "reset(task, seed)", e),
            })?;
            *state = Episode { steps: 0, over: false, reset: true, ..*state };
            let obs = convert::observation(&obs, 0).map_err(|m| bad("reset(task, seed)", m))?;
            let names = if state.runs_skills {
                let list =
                    env.call_method0("skill_names").map_err(|e| convert::py_error(py, backend, "skill_names()", e))?;
                Some(
                    list.extract::<Vec<String>>()
                        .map_err(|_| bad("skill_names()", "must return a list of str".into()))?,
                )
            } else {
                None
            };
            Ok(Reply::Observation(obs, names))
        }
        Request::Step(action) => {
            if !state.reset {
                return Err(EnvError::NotReset);
            }
            if state.over {
                return Err(EnvError::EpisodeOver);
            }
            let action_dict =
                convert::action_dict(py, &action).map_err(|e| convert::py_error(py, backend, "step", e))?;
            let result = env
                .call_method1("step", (action_dict,))
                .map_err(|e| convert::py_error(py, backend, &format!("step({action})"), e))?;
            state.steps += 1;
            let info = convert::step_result(&result, state.steps).map_err(|m| bad(&format!("step({action})"), m))?;
            // A report ends the episode whatever the Python side says (the contract every backend keeps).
            let done = info.done || matches!(action, Action::Report { .. });
            state.over = done;
            Ok(Reply::Step(Step {
                observation: info.observation,
                valid: info.valid,
                reason: info.reason,
                done,
                moves: Vec::new(),
                feedback: info.feedback,
                target: info.target,
            }))
        }
        Request::WorldState => {
            if !state.reset {
                return Err(EnvError::NotReset);
            }
            let value =
                env.call_method0("world_state").map_err(|e| convert::py_error(py, backend, "world_state()", e))?;
            convert::world_state(py, &value).map(Reply::World).map_err(|m| bad("world_state()", m))
        }
    }
}

/// A `ValueError` from `reset` means the task does not fit this backend: an invalid task, not a crash.
fn is_invalid_task(py: Python<'_>, err: &PyErr) -> Option<String> {
    err.is_instance_of::<pyo3::exceptions::PyValueError>(py).then(|| err.value(py).to_string())
}

/// Puts the venv's packages and the bundled `praxis_sims` at the front of `sys.path`.
pub(crate) fn put_packages_on_path(py: Python<'_>) -> PyResult<()> {
    let sys_path = py.import("sys")?.getattr("path")?.cast_into::<PyList>()?;
    let mut front = vec![bundled_python_dir()];
    // --env-python's environment instead of the project's venv, not beside it: two numpys must not mix.
    match crate::interpreter::interpreter_paths() {
        Some(paths) => front.extend(paths.iter().cloned()),
        None => front.extend(site_packages()),
    }
    for dir in front.iter().rev() {
        let dir = dir.to_string_lossy().to_string();
        if !sys_path.contains(&dir)? {
            sys_path.insert(0, dir)?;
        }
    }
    Ok(())
}

/// Imports the module (with the venv and the bundled package on `sys.path`) and constructs the class.
fn construct<'py>(py: Python<'py>, spec: &EnvSpec) -> Result<Bound<'py, PyAny>, StartError> {
    let fail = |message: String, fix: String| StartError::Python {
        backend: spec.name.clone(),
        module: spec.module.clone(),
        class: spec.class.clone(),
        message,
        fix,
    };
    let traceback = |e: PyErr| convert::py_error(py, &spec.name, "start", e).to_string();
    let setup = || -> PyResult<()> {
        let os = py.import("os")?;
        let environ = os.getattr("environ")?;
        for (k, v) in &spec.env_vars {
            // An explicit setting in the user's environment wins (EGL vs OSMesa is theirs to choose).
            if std::env::var_os(k).is_none() {
                environ.set_item(k, v)?;
            }
        }
        put_packages_on_path(py)
    };
    setup().map_err(|e| fail(traceback(e), "the embedded Python could not be configured".into()))?;
    let module = py.import(spec.module.as_str()).map_err(|e| {
        let missing = e.is_instance_of::<pyo3::exceptions::PyModuleNotFoundError>(py);
        let fix = if missing {
            format!(
                "run scripts/setup.sh (it makes .venv with the pinned packages), or point PRAXIS_VENV at a virtual \
                 environment that has {}; the venv found was {:?}",
                spec.module,
                site_packages()
            )
        } else if spec.name == "mujoco" {
            "MuJoCo could not load its GL library: run scripts/setup.sh (Debian: libegl1 libegl-mesa0 libopengl0 \
             libgl1-mesa-dri libosmesa6), or set MUJOCO_GL=osmesa"
                .into()
        } else {
            "fix the error above in the module".into()
        };
        fail(traceback(e), fix)
    })?;
    let class = module
        .getattr(spec.class.as_str())
        .map_err(|e| fail(traceback(e), format!("{} has no class {}", spec.module, spec.class)))?;
    let kwargs = convert::to_python(py, &spec.kwargs)
        .and_then(|k| k.cast_into::<PyDict>().map_err(PyErr::from))
        .map_err(|e| fail(traceback(e), "the env's arguments must be a JSON object".into()))?;
    class.call((), Some(&kwargs)).map_err(|e| {
        let fix = if spec.name == "mujoco" {
            "MuJoCo could not render headless: run scripts/setup.sh for the GL libraries, or try MUJOCO_GL=osmesa"
                .to_string()
        } else {
            format!("{}.{}(**kwargs) raised; see the traceback", spec.module, spec.class)
        };
        fail(traceback(e), fix)
    })
}

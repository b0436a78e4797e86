//! [`WorkerEnv`]: an env in a worker process, as a praxis [`Env`].

use std::sync::Arc;
use std::sync::atomic::Ordering;

use praxis_envs::{Action, Env, EnvError, Observation, Step, Task, WorldState};

use crate::frames::FrameReader;
use crate::process::Worker;
use crate::wire::{Reply, Request, WireError};

/// An env living in a worker process. Every call is a request over the worker's socket, answered in order; the
/// worker's death fails the call in flight and every call after with its cause, so the episode ends errored and the
/// pool (which never gives back an env that failed) makes the next one in a fresh worker.
pub struct WorkerEnv {
    worker: Arc<Worker>,
    id: u32,
    name: String,
    runs_skills: bool,
    skill_names: Option<Vec<String>>,
    frames: Option<FrameReader>,
}

impl WorkerEnv {
    /// Opens a new env in `worker`, which already counts it among its live envs.
    pub(crate) fn open(worker: Arc<Worker>) -> Result<Self, EnvError> {
        let opened = match worker.call(Request::Open) {
            Ok(Reply::Opened { env, name, runs_skills, frames_fd }) => Ok((env, name, runs_skills, frames_fd)),
            Ok(Reply::Error(e)) => Err(e.into()),
            Ok(other) => Err(unexpected(&worker, "open", &other)),
            Err(e) => Err(e),
        };
        let (id, name, runs_skills, frames_fd) = opened.inspect_err(|_| {
            worker.live.fetch_sub(1, Ordering::Relaxed);
        })?;
        let frames = frames_fd.and_then(|fd| FrameReader::open(worker.pid(), fd));
        if frames.is_none() {
            let _ = worker.send(0, Request::FramesInline { env: id });
        }
        Ok(Self { worker, id, name, runs_skills, skill_names: None, frames })
    }

    /// Whether frames come through shared memory (else inline in the replies).
    pub fn shares_frames(&self) -> bool {
        self.frames.is_some()
    }

    /// The worker's process id.
    pub fn worker_pid(&self) -> u32 {
        self.worker.pid()
    }

    fn bad(&self, what: &str, message: String) -> EnvError {
        EnvError::Backend {
            backend: self.name.clone(),
            message: format!("{what} from env worker {}: {message}", self.worker.pid()),
        }
    }
}

/// The env's error; a MemoryError under a memory limit says which limit.
fn error(worker: &Worker, e: WireError) -> EnvError {
    match (EnvError::from(e), worker.memory_mb()) {
        (EnvError::Backend { backend, message }, Some(mb)) if message.contains("MemoryError") => EnvError::Backend {
            backend,
            message: format!("{message}\n(the env worker's memory limit is {mb} MiB: env_worker_memory_mb)"),
        },
        (e, _) => e,
    }
}

fn unexpected(worker: &Worker, asked: &str, reply: &Reply) -> EnvError {
    let said = match reply {
        Reply::Hello { .. } => "hello",
        Reply::Opened { .. } => "opened",
        Reply::Observation { .. } => "an observation",
        Reply::Step(_) => "a step",
        Reply::World(_) => "a world state",
        Reply::Error(_) => "an error",
    };
    EnvError::Backend {
        backend: worker.backend().to_string(),
        message: format!("env worker {} answered {asked} with {said}", worker.pid()),
    }
}

impl Env for WorkerEnv {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, task: &Task, seed: u64) -> Result<Observation, EnvError> {
        self.skill_names = None;
        match self.worker.call(Request::Reset { env: self.id, task: task.clone(), seed })? {
            Reply::Observation { observation, skill_names } => {
                let o =
                    observation.into_observation(self.frames.as_ref()).map_err(|m| self.bad("reset", m.to_string()))?;
                self.skill_names = skill_names;
                Ok(o)
            }
            Reply::Error(e) => Err(error(&self.worker, e)),
            other => Err(unexpected(&self.worker, "reset", &other)),
        }
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        match self.worker.call(Request::Step { env: self.id, action: action.clone() })? {
            Reply::Step(s) => s.into_step(self.frames.as_ref()).map_err(|m| self.bad("step", m.to_string())),
            Reply::Error(e) => Err(error(&self.worker, e)),
            other => Err(unexpected(&self.worker, "step", &other)),
        }
    }

    fn world_state(&self) -> Result<WorldState, EnvError> {
        match self.worker.call(Request::WorldState { env: self.id })? {
            Reply::World(w) => Ok(w),
            Reply::Error(e) => Err(error(&self.worker, e)),
            other => Err(unexpected(&self.worker, "world_state", &other)),
        }
    }

    fn runs_skills(&self) -> bool {
        self.runs_skills
    }

    fn skill_names(&self) -> Option<Vec<String>> {
        self.skill_names.clone()
    }
}

impl Drop for WorkerEnv {
    fn drop(&mut self) {
        // No reply is awaited: a worker closing a slow simulator holds up nothing here.
        let _ = self.worker.send(0, Request::Close { env: self.id });
        self.worker.live.fetch_sub(1, Ordering::Relaxed);
    }
}

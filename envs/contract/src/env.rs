//! The environment contract every backend implements: the built-in house world, MuJoCo, AI2-THOR.

use serde::{Deserialize, Serialize};

use crate::action::Action;
use crate::observation::Observation;
use crate::world_state::WorldState;

/// What a world needs to start an episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Task {
    /// Episode id, unique within its pack.
    pub id: String,
    /// The instruction given to the agent (worlds may ignore it).
    pub instruction: String,
    /// Backend-specific scene data; the house world and the MuJoCo backend read a house scene (praxis-house's
    /// `Scene`), an external episode's backend the reference to its own.
    pub scene: serde_json::Value,
}

/// The result of one [`Env::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The observation after the action.
    pub observation: Observation,
    /// Whether the world could carry out the action.
    pub valid: bool,
    /// A short reason when it could not ("nothing to pick at that pixel"); shown to models only with feedback on.
    pub reason: Option<String>,
    /// The episode ended (the agent reported).
    pub done: bool,
    /// The low-level actions a skill ran, in order, each with whether the world accepted it (empty for every
    /// other action): what a recording shows inside a skill step.
    pub moves: Vec<(Action, bool)>,
    /// The backend's own words for a skill's outcome, shown to the model as they are (an EmbodiedBench env's
    /// `env_feedback`); `None` when praxis words it from `valid` and `reason`.
    pub feedback: Option<String>,
    /// The object an `interact_pixel` resolved to (the one under the pixel), whether or not the world then did what
    /// was asked; `None` for other actions, for a pixel on nothing, and from a backend that does not say.
    pub target: Option<String>,
}

/// Why a backend could not do what was asked. Invalid actions are not errors: they are `Step { valid: false }`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EnvError {
    /// `step` or `world_state` before `reset`.
    #[error("the environment has not been reset: call reset(task, seed) first")]
    NotReset,
    /// `step` after the episode ended.
    #[error("the episode has ended (the agent reported): reset before stepping again")]
    EpisodeOver,
    /// The task cannot be loaded by this backend.
    #[error("task {task_id}: {reason}")]
    InvalidTask {
        /// The episode id.
        task_id: String,
        /// What is wrong, and the fix.
        reason: String,
    },
    /// The backend itself failed (a simulator crash, a Python exception with its traceback).
    #[error("{backend} failed: {message}")]
    Backend {
        /// Which backend.
        backend: String,
        /// What happened.
        message: String,
    },
}

/// A simulator the agent acts in.
///
/// # Contract
/// - **Synchronous.** Calls block until the world has done the work. Callers that are async run an env on its own
///   thread (or `spawn_blocking`); implementations never spawn async tasks.
/// - **Threading.** An env is `Send`: it may be moved to a worker thread, then is used from that one thread. A
///   backend whose native handle is bound to a thread (an EGL context, a Python interpreter state) keeps that handle
///   on a thread of its own and talks to it over a channel.
/// - **Determinism.** The same task, seed and action sequence give the same frames and world states, byte for byte.
///   The seed is the only source of randomness.
/// - **Failure.** An action the world cannot carry out is *not* an error: `step` returns `valid: false` with a
///   reason and the world unchanged. Errors are for broken backends or tasks; after an error the episode is
///   abandoned. No input, however malformed (NaN pixels, huge step counts), may panic.
/// - `report` ends the episode: the step returns `done: true`, and further steps return [`EnvError::EpisodeOver`].
pub trait Env: Send {
    /// A short backend name for logs and manifests (`house`, `mujoco`).
    fn name(&self) -> &str;

    /// Starts the task with a seed and returns the first observation (step index 0).
    fn reset(&mut self, task: &Task, seed: u64) -> Result<Observation, EnvError>;

    /// Carries out one action.
    fn step(&mut self, action: &Action) -> Result<Step, EnvError>;

    /// The hidden world state after the last reset or step: what goal predicates read.
    fn world_state(&self) -> Result<WorldState, EnvError>;

    /// Whether `step` runs [`Action::Skill`] itself. A backend that does not is wrapped in the house's skill env
    /// (praxis-house's `SkillEnv`) for episodes of the skill interface; one that does (an EmbodiedBench env, whose
    /// skills are its actions) takes skill ids as they are.
    fn runs_skills(&self) -> bool {
        false
    }

    /// The numbered skill list of the episode the last reset started (ids are positions), for an env that
    /// [runs skills](Env::runs_skills): what the model is shown and what its ids mean. `None` for other envs.
    fn skill_names(&self) -> Option<Vec<String>> {
        None
    }
}

/// An env behind a box or a `&mut` is that env: every call forwarded.
macro_rules! forward_env {
    ($($ty:ty),*) => {$(
        impl<E: Env + ?Sized> Env for $ty {
            fn name(&self) -> &str {
                (**self).name()
            }
            fn reset(&mut self, task: &Task, seed: u64) -> Result<Observation, EnvError> {
                (**self).reset(task, seed)
            }
            fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
                (**self).step(action)
            }
            fn world_state(&self) -> Result<WorldState, EnvError> {
                (**self).world_state()
            }
            fn runs_skills(&self) -> bool {
                (**self).runs_skills()
            }
            fn skill_names(&self) -> Option<Vec<String>> {
                (**self).skill_names()
            }
        }
    )*};
}
forward_env!(Box<E>, &mut E);

/// Makes envs of one backend, for runners that need one per worker or per episode in flight.
///
/// The closure may be called from any thread (blocking: a Python backend starts an interpreter thread); each env
/// it returns is then used from one thread at a time, per the [`Env`] contract.
#[derive(Clone)]
pub struct EnvFactory {
    name: String,
    make: std::sync::Arc<dyn Fn() -> Result<Box<dyn Env>, EnvError> + Send + Sync>,
    own_threads: bool,
    made_with: Option<serde_json::Value>,
}

impl EnvFactory {
    /// A factory named `name` (what manifests and recordings record as the backend).
    pub fn new(name: &str, make: impl Fn() -> Result<Box<dyn Env>, EnvError> + Send + Sync + 'static) -> Self {
        Self { name: name.to_string(), make: std::sync::Arc::new(make), own_threads: false, made_with: None }
    }

    /// Records what the envs were made with besides the backend's name (a JSON object of the settings that change
    /// what they do or show), so a recording can say it and re-simulation can make the same env.
    pub fn with_made_with(mut self, settings: serde_json::Value) -> Self {
        self.made_with = Some(settings);
        self
    }

    /// What the envs were made with besides the backend's name, when it is more than the name.
    pub fn made_with(&self) -> Option<&serde_json::Value> {
        self.made_with.as_ref()
    }

    /// Marks the envs as running on threads of their own (the Python bridge's: each env is a thread with its
    /// interpreter state and renderer), so a call only waits for that thread. The runner then does not queue their
    /// calls behind a pool the size of the cores, which would cap how many simulators work at once.
    pub fn with_own_threads(mut self) -> Self {
        self.own_threads = true;
        self
    }

    /// Whether the envs run on threads of their own (see [`EnvFactory::with_own_threads`]).
    pub fn has_own_threads(&self) -> bool {
        self.own_threads
    }

    /// The backend's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// A new env.
    pub fn make(&self) -> Result<Box<dyn Env>, EnvError> {
        (self.make)()
    }
}

impl std::fmt::Debug for EnvFactory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvFactory").field("name", &self.name).finish_non_exhaustive()
    }
}

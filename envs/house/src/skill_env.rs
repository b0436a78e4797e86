//! [`SkillEnv`]: the skill interface over any backend built from house scenes. It wraps an env, and runs
//! [`Action::Skill`] as the low-level actions the wrapped env has (through [`SkillExecutor`]); every other
//! action passes through unchanged. The episode's numbered list ([`skills_for_scene`]) is made from the task's
//! scene at reset, so the ids a model is shown are the ids that run.
//!
//! A skill is one step: its `Step` carries the frame and world after its last move, `valid` when the skill did
//! what it says, the failure's reason otherwise, and the moves themselves ([`Step::moves`]) for the recording.

use praxis_envs::action::{Action, ActionLimits};
use praxis_envs::env::{Env, EnvError, Step, Task};
use praxis_envs::observation::Observation;
use praxis_envs::world_state::WorldState;

use super::scene::Scene;
use super::skill_exec::SkillExecutor;
use super::skills::{Skill, SkillSet, skills_of};

/// An env that also runs skills. Threading and failure rules are the wrapped env's: a backend error inside a
/// skill is returned as the step's error.
pub struct SkillEnv<E: Env = Box<dyn Env>> {
    inner: E,
    limits: ActionLimits,
    set: SkillSet,
    episode: Option<SkillEpisode>,
}

struct SkillEpisode {
    /// `None` when the task's scene is not a house scene: skills then fail with the reason.
    executor: Option<SkillExecutor>,
    skills: Vec<Skill>,
    /// The observation the last reset or step left (a failed skill that moved nothing returns it again).
    last: Observation,
}

impl<E: Env> SkillEnv<E> {
    /// Wraps `inner`; navigation inside skills keeps to `limits`.
    pub fn new(inner: E, limits: ActionLimits) -> Self {
        Self { inner, limits, set: SkillSet::Alfred, episode: None }
    }

    /// Runs the skills of `set` (EB-ALFRED's unless told).
    pub fn with_set(mut self, set: SkillSet) -> Self {
        self.set = set;
        self
    }
}

impl<E: Env> Env for SkillEnv<E> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn reset(&mut self, task: &Task, seed: u64) -> Result<Observation, EnvError> {
        self.episode = None;
        let obs = self.inner.reset(task, seed)?;
        let (executor, skills) = match Scene::from_value(&task.scene) {
            Ok(scene) => {
                let skills = skills_of(&scene, self.set);
                (Some(SkillExecutor::new(scene, self.limits, self.set)), skills)
            }
            Err(_) => (None, Vec::new()),
        };
        self.episode = Some(SkillEpisode { executor, skills, last: obs.clone() });
        Ok(obs)
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let episode = self.episode.as_mut().ok_or(EnvError::NotReset)?;
        let Action::Skill { id } = action else {
            let step = self.inner.step(action)?;
            episode.last = step.observation.clone();
            return Ok(step);
        };
        let Some(executor) = episode.executor.as_mut() else {
            return Err(EnvError::InvalidTask {
                task_id: String::new(),
                reason: "the skill interface needs a house scene (rooms, walls, objects) to plan skills over".into(),
            });
        };
        let Some(skill) = usize::try_from(*id).ok().and_then(|i| episode.skills.get(i)) else {
            let reason =
                format!("there is no skill {id}: the list has ids 0 to {}", episode.skills.len().saturating_sub(1));
            return Ok(Step {
                observation: episode.last.clone(),
                valid: false,
                reason: Some(reason),
                done: false,
                moves: vec![],
                feedback: None,
                target: None,
            });
        };
        let mut watched = Watched { inner: &mut self.inner, last: None };
        let outcome = executor.run(&mut watched, skill)?;
        if let Some(obs) = watched.last {
            episode.last = obs;
        }
        let reason = (!outcome.success).then(|| outcome.feedback.clone());
        Ok(Step {
            observation: episode.last.clone(),
            valid: outcome.success,
            reason,
            done: false,
            moves: outcome.moves,
            feedback: None,
            target: None,
        })
    }

    fn world_state(&self) -> Result<WorldState, EnvError> {
        self.inner.world_state()
    }

    fn runs_skills(&self) -> bool {
        true
    }

    fn skill_names(&self) -> Option<Vec<String>> {
        self.episode.as_ref().map(|e| e.skills.iter().map(Skill::to_string).collect())
    }
}

/// The wrapped env as the executor drives it, keeping the last observation its moves returned.
struct Watched<'a> {
    inner: &'a mut dyn Env,
    last: Option<Observation>,
}

impl Env for Watched<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn reset(&mut self, task: &Task, seed: u64) -> Result<Observation, EnvError> {
        self.inner.reset(task, seed)
    }
    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let step = self.inner.step(action)?;
        self.last = Some(step.observation.clone());
        Ok(step)
    }
    fn world_state(&self) -> Result<WorldState, EnvError> {
        self.inner.world_state()
    }
}

//! Moves and turns of any length on a world that caps one navigate call's steps.

use praxis_envs::{Action, Env, EnvError, Observation, Step, WorldState};

/// A world that caps one navigate call's steps, made to take moves and turns of any length: a longer one runs as
/// calls of at most the cap, stopping at the first the world refuses (so a move still stops at its first block).
/// Its observations count its own steps (the contract's step index), not the calls it made.
pub(super) struct UnitMoves<'a> {
    inner: Box<dyn Env + 'a>,
    steps: u32,
}

impl<'a> UnitMoves<'a> {
    /// `inner`, taking moves of any length.
    pub(super) fn new(inner: Box<dyn Env + 'a>) -> Self {
        Self { inner, steps: 0 }
    }
}

impl Env for UnitMoves<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn reset(&mut self, task: &praxis_envs::Task, seed: u64) -> Result<Observation, EnvError> {
        self.steps = 0;
        self.inner.reset(task, seed)
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let cap = praxis_envs::action::MAX_NAVIGATE_STEPS;
        self.steps += 1;
        let mut step = match *action {
            // A malformed count goes to the world as it is, which refuses it.
            Action::Navigate { direction, steps } if steps > cap => {
                let mut left = steps;
                loop {
                    let chunk = left.min(cap);
                    let step = self.inner.step(&Action::Navigate { direction, steps: chunk })?;
                    left -= chunk;
                    if left == 0 || !step.valid || step.done {
                        break step;
                    }
                }
            }
            _ => self.inner.step(action)?,
        };
        step.observation.step_index = self.steps;
        Ok(step)
    }

    fn world_state(&self) -> Result<WorldState, EnvError> {
        self.inner.world_state()
    }

    fn skill_names(&self) -> Option<Vec<String>> {
        self.inner.skill_names()
    }
}

//! The seeded random baseline: uniform over the action language, with rare reports.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use praxis_envs::action::{Action, Direction, ReportStatus, Verb};
use praxis_envs::policy::Policy;
use praxis_envs::world_state::WorldState;

/// Picks actions at random from a seed; ignores what it sees. A chance-level reference for W and B.
pub struct RandomPolicy {
    rng: ChaCha8Rng,
}

impl RandomPolicy {
    /// A policy drawing from `seed`.
    pub fn new(seed: u64) -> Self {
        Self { rng: ChaCha8Rng::seed_from_u64(seed) }
    }
}

impl Policy for RandomPolicy {
    fn name(&self) -> &str {
        "random"
    }

    fn next_action(&mut self, _world: &WorldState) -> Action {
        let roll = self.rng.random_range(0..20);
        match roll {
            0 => {
                let status = if self.rng.random_bool(0.5) { ReportStatus::Success } else { ReportStatus::Failure };
                let answer = match self.rng.random_range(0..3) {
                    0 => Some("yes".to_string()),
                    1 => Some("no".to_string()),
                    _ => None,
                };
                Action::Report { status, answer }
            }
            1..=11 => Action::Navigate {
                direction: Direction::ALL[self.rng.random_range(0..Direction::ALL.len())],
                steps: self.rng.random_range(1..=3),
            },
            _ => Action::InteractPixel {
                // The six function-call verbs: the baseline's draws stay what they were before slicing existed.
                verb: Verb::ALL[self.rng.random_range(0..6)],
                x: f64::from(self.rng.random_range(0..=1000u32)),
                y: f64::from(self.rng.random_range(0..=1000u32)),
            },
        }
    }
}

/// The skill interface's random baseline: one skill a turn, uniform over the episode's list of `skills` skills
/// (EmbodiedBench's chance level: its budgets end the episode).
pub struct RandomSkills {
    rng: ChaCha8Rng,
}

impl RandomSkills {
    /// Draws from `seed`.
    pub fn new(seed: u64) -> Self {
        Self { rng: ChaCha8Rng::seed_from_u64(seed) }
    }

    /// The next skill id of a list of `skills` (the list is the env's, known only after its reset).
    pub fn next_skill(&mut self, skills: u32) -> u32 {
        self.rng.random_range(0..skills.max(1))
    }
}

//! Policies that act without a model: the oracle and the random baseline implement this.

use crate::action::Action;
use crate::world_state::WorldState;

/// Chooses the next action from the privileged world state, without a model.
///
/// An agent that looks at pixels or text is a model, asked through praxis-agent's model actor; a policy plans
/// over the state (the oracle) or ignores it (the random baseline). Policies are deterministic given their
/// construction arguments (including any seed).
pub trait Policy: Send {
    /// A short name for results (`oracle`, `random`).
    fn name(&self) -> &str;

    /// The next action given the hidden state.
    fn next_action(&mut self, world: &WorldState) -> Action;
}

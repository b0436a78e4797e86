//! Policies that act without a model: the oracle and the random baseline implement this.

use crate::action::Action;
use crate::observation::Observation;
use crate::world_state::WorldState;

/// Chooses the next action.
///
/// `world` is the privileged state (for oracles); a policy that should see only pixels ignores it.
/// Policies are deterministic given their construction arguments (including any seed).
pub trait Policy: Send {
    /// A short name for results (`oracle`, `random`).
    fn name(&self) -> &str;

    /// The next action given what the agent sees and the hidden state.
    fn next_action(&mut self, observation: &Observation, world: &WorldState) -> Action;
}

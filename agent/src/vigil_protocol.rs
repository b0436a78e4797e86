//! VIGIL's own prompt text, where the user has VIGIL installed (`--protocol vigil`): the [`VigilTexts`] seam, which
//! the CLI fills from the install's `vigil.agent.prompts` through the Python bridge, and what a run records of it.
//! The VIGIL interface's turns (`interface/vigil/turns.rs`) ask it; without it they use praxis's wording of VIGIL's
//! sections (praxis-vigil's `prompt.rs`). The layout, the reading of replies and the rules are the same either way.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

/// The text of VIGIL's prompt, built by its own code.
pub trait VigilTexts: Send + Sync {
    /// The system prompt of an episode asked `instruction` (`build_agent_system_prompt`, with the profile's prompt
    /// policy and the coordinate hint).
    fn system_prompt(&self, instruction: &str) -> Result<String, TextsError>;

    /// A frame's text (`build_agent_observation_text`): with `tail`, the current turn's (metadata, then its guidance
    /// paragraph); without, the history's (metadata only). `step_index` counts from 0; `previous_action` is the
    /// previous step's action as VIGIL writes it; `frame` the frame's width and height.
    fn observation_text(
        &self,
        step_index: u32,
        previous_action: Option<&str>,
        frame: (u32, u32),
        tail: bool,
    ) -> Result<String, TextsError>;
}

/// VIGIL's code could not build the text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct TextsError {
    /// What it said.
    pub message: String,
}

/// What a run records of VIGIL's prompt: the profile and prompt policy it was built with, and their hashes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VigilRecord {
    /// The agent profile (`pure_rgb_dialogue_history_baseline`).
    pub profile: String,
    /// The prompt policy's name.
    pub policy_name: String,
    /// Its version.
    pub policy_version: String,
    /// VIGIL's hash of the policy (`get_prompt_policy_metadata`'s `policy_sha256`).
    pub policy_sha256: String,
    /// The hash of the system prompt the profile renders (its `rendered_prompt_sha256`).
    pub rendered_prompt_sha256: String,
    /// Where the text was read from (the package's directory).
    pub source: String,
}

/// VIGIL's texts as the settings carry them: shared, and equal only to themselves.
#[derive(Clone)]
pub struct VigilRuntime(pub Arc<dyn VigilTexts>);

impl std::fmt::Debug for VigilRuntime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("VigilRuntime")
    }
}

impl PartialEq for VigilRuntime {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

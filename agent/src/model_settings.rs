//! How a model is asked and its replies are used: the settings a run gives the model actor, recorded in the
//! manifest.

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use crate::client::Sampling;
use crate::eb_protocol::{EmbodiedBench, Protocol};
use crate::prompt::PromptConfig;

/// How a model is asked and its replies are used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelSettings {
    /// Prompt settings.
    pub prompt: PromptConfig,
    /// Decoding settings.
    pub sampling: Sampling,
    /// Offer the tool schema (off: calls are read from text).
    pub tools: bool,
    /// Execute every call of a reply in order (EmbodiedBench-style plans) instead of the first only.
    pub plan_mode: bool,
    /// End the episode after this many unusable replies in a row.
    pub max_consecutive_invalid: u32,
    /// Read only the strict reply forms: no normalisation (see [`crate::parse::Normalisation`]).
    pub strict_replies: bool,
    /// Constrain each reply to one well-formed call by sending its JSON schema as `response_format` (the server
    /// decodes under a grammar); calls are then read from the reply text, so the tool schema is not sent.
    pub response_schema: bool,
    /// For the skill interface: send the plan's JSON schema as `response_format` (EmbodiedBench does this for
    /// served models); off, the plan is read from free text.
    pub plan_schema: bool,
    /// End an episode once its model calls have used this many tokens (prompt and completion, as the server
    /// counts them): the turn that reaches it still runs, then the episode ends as it stands, its row saying so.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_episode_tokens: Option<u64>,
    /// Record each turn's prompt and completion token ids and logprobs as the server gave them (`--record-tokens`;
    /// not written when off, so other runs' manifests keep their bytes).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub record_tokens: bool,
    /// The protocol's record (praxis's own unless EmbodiedBench's; not written when praxis's).
    #[serde(skip_serializing_if = "Protocol::is_praxis")]
    pub protocol: Protocol,
    /// EmbodiedBench's planner for `--protocol embodiedbench` (made by the CLI; not serialised, its record is).
    #[serde(skip)]
    pub embodiedbench: Option<EbRuntime>,
}

/// EmbodiedBench's planner as the settings carry it: shared, and equal only to itself.
#[derive(Debug, Clone)]
pub struct EbRuntime(pub Arc<EmbodiedBench>);

impl PartialEq for EbRuntime {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl Default for ModelSettings {
    fn default() -> Self {
        Self {
            prompt: PromptConfig::default(),
            sampling: Sampling::default(),
            tools: true,
            plan_mode: false,
            max_consecutive_invalid: 10,
            strict_replies: false,
            response_schema: false,
            plan_schema: true,
            max_episode_tokens: None,
            record_tokens: false,
            protocol: Protocol::Praxis,
            embodiedbench: None,
        }
    }
}

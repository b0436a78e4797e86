//! What a recording holds, as typed values.

use praxis_envs::{Action, AgentPose};
use serde::{Deserialize, Serialize};

use crate::pack::Episode;

/// The episode header: enough to re-simulate without the pack.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeHeader {
    /// Pack name.
    pub pack: String,
    /// Pack SHA-256.
    pub pack_sha256: String,
    /// The backend that ran it (`house`, `mujoco`, ...): what re-simulation must use.
    #[serde(default = "house")]
    pub env: String,
    /// What the backend was made with besides its name (`labels`, `env_args`), when more than the name: what
    /// re-simulation makes it with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub env_made_with: Option<serde_json::Value>,
    /// The episode's seed.
    pub seed: u64,
    /// BLAKE3 of the first frame.
    pub frame_blake3: String,
    /// The goal's atoms and value after reset.
    pub predicates: Vec<(String, bool)>,
    /// The goal after reset.
    pub goal: Option<bool>,
    /// The agent's pose after reset (for the top-down map), when the backend reports one.
    #[serde(default)]
    pub agent: Option<AgentPose>,
    /// Width and height of the frames the model saw, in pixels (the click point's space).
    #[serde(default)]
    pub frame_size: Option<[u32; 2]>,
    /// The whole episode (id, family, instruction, goal, expected report, budget, scene).
    pub episode: Episode,
}

/// The model call behind a step, when there was one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelExchange {
    /// The prompt text (images are referenced as `image:N`, never inlined).
    pub request_text: String,
    /// Images sent with the request (count).
    pub images: u32,
    /// The raw reply.
    pub raw_reply: Option<String>,
    /// The model's reasoning.
    pub reasoning: Option<String>,
    /// The server's finish reason.
    pub finish_reason: Option<String>,
    /// Why the reply could not be used.
    pub reply_error: Option<String>,
    /// The turn as tokens (`--record-tokens`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tokens: Option<Box<super::tokens::TurnTokens>>,
}

/// One recorded step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedStep {
    /// 1-based step.
    pub step: u32,
    /// The action executed (absent for an unusable reply).
    pub action: Option<Action>,
    /// Whether the step was valid.
    pub valid: bool,
    /// The world's reason for refusing it.
    pub reason: Option<String>,
    /// Goal atoms after the step.
    pub predicates: Vec<(String, bool)>,
    /// The goal after the step.
    pub goal: Option<bool>,
    /// The agent's pose after the step, when the backend reports one.
    #[serde(default)]
    pub agent: Option<AgentPose>,
    /// BLAKE3 of the frame the model saw after the step.
    pub frame_blake3: String,
    /// The model call, if the step had one.
    pub model: Option<ModelExchange>,
    /// For a skill of the skill interface: its name, its feedback and the low-level moves it ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skill: Option<SkillStep>,
    /// The benchmark's judgement of the step, where its interface judges steps (VIGIL's `judge_result`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub judged: Option<serde_json::Value>,
}

/// What a recording keeps of one skill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SkillStep {
    /// The skill's name in the episode's list ("find a fridge").
    pub name: String,
    /// The feedback the agent was given.
    pub feedback: String,
    /// The low-level actions it ran, in canonical text, each with whether the world accepted it.
    pub moves: Vec<(String, bool)>,
}

/// The end of a recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingSummary {
    /// World completion.
    pub w: Option<bool>,
    /// Benchmark success.
    pub b: bool,
    /// Outcome class name.
    pub outcome: String,
    /// Efficiency-weighted B (SPL-B); named `score` in recordings made before the name said what it is.
    #[serde(alias = "score")]
    pub spl_b: f64,
    /// The error that ended the episode, if any.
    pub error: Option<String>,
}

/// A recording read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The header.
    pub header: EpisodeHeader,
    /// Every step, in order.
    pub steps: Vec<RecordedStep>,
    /// The summary, absent when the run died mid-episode.
    pub summary: Option<RecordingSummary>,
    /// The frames as stored (JPEG or PNG), the first view first.
    pub frames: Vec<Vec<u8>>,
}

fn house() -> String {
    "house".into()
}

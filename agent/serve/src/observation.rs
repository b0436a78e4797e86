//! What a client is shown: the observation of each turn and of the end, the reward, and the episode's state.
//!
//! Every observation carries the episode's identity and budget; a turn's also carries the frame (base64, as
//! OpenEnv's image envs carry theirs), the text description, the available actions (the tool schema, or the
//! numbered skills), what the last step ran, and `request`: the chat-completions body `praxis run` would send
//! its model for this turn (the prompt, the frames, the decoding), so a trainer's model is asked exactly as
//! praxis asks one. The end's observation carries the results row in `info.result`.

use base64::Engine;
use praxis_agent::episode_loop::FinishedEpisode;
use praxis_agent::interface::goal_progress;
use praxis_episodes::Episode;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::remote::Shown;

/// Which reward a step returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum RewardKind {
    /// 1 at the end when the goal holds (W; a skill episode's success), else 0; 0 before the end.
    #[default]
    Success,
    /// Dense: each step's change in the fraction of the goal's parts that hold (the first step's from 0, so the
    /// parts that held at the start count there), so an episode's rewards sum to its final progress (a skill
    /// episode's row's `progress`, EB-Habitat's latched).
    Progress,
    /// VIGIL's B at the end (W and a truthful terminal report; a skill episode's success), else 0.
    B,
}

impl RewardKind {
    /// The name.
    pub fn as_str(self) -> &'static str {
        praxis_envs::variant_name::variant_name(&self)
    }
}

/// A play as its observations name it.
#[derive(Debug, Clone)]
pub struct Play {
    /// The episode as the pack has it.
    pub episode: Episode,
    /// The play's id (the row's).
    pub play_id: String,
    /// The step budget.
    pub max_steps: u32,
    /// The invalid actions that end the episode, if capped.
    pub max_invalid: Option<u32>,
}

/// An observation as it is written: fields in alphabetical order (as a JSON map writes them), the frame and the
/// request body written once each, not copied into a tree first.
#[derive(Serialize)]
struct Written<'a> {
    available_actions: Actions<'a>,
    episode_id: &'a str,
    executed: Vec<Value>,
    family: &'a str,
    image: Option<String>,
    image_mime: Option<&'a str>,
    info: Value,
    instruction: &'a str,
    interface: &'a str,
    max_invalid: Option<u32>,
    max_steps: u32,
    play_id: &'a str,
    request: Option<&'a serde_json::value::RawValue>,
    step: u32,
    text: Option<&'a str>,
}

#[derive(Serialize)]
#[serde(untagged)]
enum Actions<'a> {
    Schema(&'static Value),
    Skills(&'a [String]),
}

impl Play {
    fn written<'a>(&'a self, step: u32, info: Value) -> Written<'a> {
        let e = &self.episode;
        Written {
            available_actions: Actions::Skills(&[]),
            episode_id: &e.id,
            executed: Vec::new(),
            family: e.family.code(),
            image: None,
            image_mime: None,
            info,
            instruction: &e.instruction,
            interface: e.interface.as_str(),
            max_invalid: self.max_invalid,
            max_steps: self.max_steps,
            play_id: &self.play_id,
            request: None,
            step,
            text: None,
        }
    }

    /// A turn's observation; `skills` is the episode's numbered list (skill episodes).
    pub fn turn<'a>(
        &'a self,
        shown: &'a Shown,
        skills: &'a [String],
        request: &'a serde_json::value::RawValue,
    ) -> impl Serialize + 'a {
        let mut w = self.written(shown.step, json!({"result": null}));
        w.image = shown.frame.as_ref().map(|f| base64::engine::general_purpose::STANDARD.encode(&f.bytes));
        w.image_mime = shown.frame.as_ref().map(|f| f.mime);
        w.text = shown.text.as_deref();
        w.available_actions = match praxis_agent::interface::of_checked(&self.episode.interface).action_schema() {
            Some(schema) => Actions::Schema(schema),
            None => Actions::Skills(skills),
        };
        w.executed = shown.executed.iter().map(|e| json!({"action": e.action, "feedback": e.feedback})).collect();
        w.request = Some(request);
        w
    }

    /// The end's observation: no frame, the results row in `info.result`.
    pub fn end<'a>(&'a self, finished: &'a FinishedEpisode) -> impl Serialize + 'a {
        let r = &finished.result;
        self.written(r.steps, json!({"result": r, "error": r.error}))
    }
}

/// The reward of a turn reached after a step: the change of progress (dense), else 0.
pub fn turn_reward(kind: RewardKind, before: f64, now: f64) -> f64 {
    match kind {
        RewardKind::Progress => now - before,
        RewardKind::Success | RewardKind::B => 0.0,
    }
}

/// The reward of the step that ended the episode (`before`: the progress the last turn showed).
pub fn end_reward(kind: RewardKind, before: f64, finished: &FinishedEpisode, episode: &Episode) -> f64 {
    let r = &finished.result;
    let one = |yes: bool| if yes && r.error.is_none() { 1.0 } else { 0.0 };
    match kind {
        RewardKind::Success => one(r.w == Some(true)),
        RewardKind::B => one(r.b),
        RewardKind::Progress => {
            let end = r
                .progress
                .unwrap_or_else(|| finished.world.as_ref().map_or(before, |w| goal_progress(episode.goal.as_ref(), w)));
            end - before
        }
    }
}

//! Prompts: versioned template files, and the per-turn message builder.
//!
//! The templates live in `agent/prompts/` and are compiled in. Distances, angles and ranges are filled in from the
//! action and physics constants, never written as literal text, so the prompt cannot drift from the world. The
//! SHA-256 recorded in every run manifest covers all text the builder adds: both templates, every fragment below,
//! the constants' values and the tool and call schemas (made from the same constants), so a result always names the
//! exact prompt it was produced with.

use praxis_envs::observation::hex;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::client::{ChatMessage, Part};
pub use praxis_frames::ImageFormat;

/// The template version: bump when the templates change meaning.
pub const PROMPT_VERSION: &str = "house-v1";
const SYSTEM: &str = include_str!("../prompts/system.txt");
const TURN: &str = include_str!("../prompts/turn.txt");

// The text the builder adds around the templates' slots.
const FEEDBACK_NOTE: &str = " unless it says so below each turn";
const HISTORY_HEADING: &str = "Your previous actions:\n";
const DONE_MARK: &str = " -> done";
const FAILED_MARK: &str = " -> failed: ";
const NOT_POSSIBLE: &str = "not possible";
const LAST_FAILED: &str = "Your last action did not work: ";
const WHAT_YOU_SEE: &str = "What you see:\n";
const UNUSABLE: &str = "Your last reply could not be used: ";

/// The constants the system prompt states, by their slot names.
fn constants() -> [(&'static str, String); 5] {
    use praxis_envs::action::{MOVE_STEP_METRES, PIXEL_COORD_MAX, TILT_STEP_DEGREES, TURN_STEP_DEGREES};
    use praxis_house::physics::INTERACTION_RANGE_M;
    [
        ("turn_step_degrees", TURN_STEP_DEGREES.to_string()),
        ("tilt_step_degrees", TILT_STEP_DEGREES.to_string()),
        ("move_step_metres", MOVE_STEP_METRES.to_string()),
        ("pixel_coord_max", PIXEL_COORD_MAX.to_string()),
        ("interaction_range_m", INTERACTION_RANGE_M.to_string()),
    ]
}

/// SHA-256 over everything the prompt builder adds: the templates, its fragments and the constants it fills in
/// (each part followed by a zero byte, so no two sets of parts hash alike).
pub fn prompt_sha256() -> String {
    let mut h = Sha256::new();
    let fragments =
        [FEEDBACK_NOTE, HISTORY_HEADING, DONE_MARK, FAILED_MARK, NOT_POSSIBLE, LAST_FAILED, WHAT_YOU_SEE, UNUSABLE];
    for part in [SYSTEM, TURN].into_iter().chain(fragments) {
        h.update(part.as_bytes());
        h.update([0u8]);
    }
    for (name, value) in constants() {
        h.update(name.as_bytes());
        h.update(b"=");
        h.update(value.as_bytes());
        h.update([0u8]);
    }
    // The schemas the model is offered (tools) or held to (response_format) are part of what it is asked.
    for schema in [crate::client::tool_schema(), crate::client::call_schema()] {
        h.update(schema.to_string().as_bytes());
        h.update([0u8]);
    }
    hex(&h.finalize())
}

/// What the model sees of the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum ObservationMode {
    /// The camera frame.
    Image,
    /// The world's text description (language-only agents).
    Text,
    /// Both.
    Both,
}

/// Prompt settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PromptConfig {
    /// Image, text or both.
    pub observation: ObservationMode,
    /// Previous frames sent as images besides the current one.
    pub history_frames: usize,
    /// Tell the model whether its last action worked, with the world's reason.
    pub feedback: bool,
    /// Frame encoding.
    pub image_format: ImageFormat,
    /// The navigate step cap.
    pub max_steps_per_move: u32,
    /// How earlier turns are shown (not written when `log`, so other runs' manifests keep their bytes).
    #[serde(skip_serializing_if = "HistoryLayout::is_log")]
    pub history: HistoryLayout,
}

/// How a function-call prompt shows earlier turns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum HistoryLayout {
    /// Each turn is the system message and one user message whose text lists the actions so far.
    #[default]
    Log,
    /// One conversation that grows: each turn adds the model's reply as an assistant message, then a user message
    /// with the new frame and text. Every frame stays in its own message, so `history_frames` does not apply;
    /// replies are read from their text (tools off), since a tool call in history needs a tool result message.
    Chat,
}

impl HistoryLayout {
    fn is_log(&self) -> bool {
        *self == Self::Log
    }
}

/// One past step, as the text log shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct PastStep {
    /// The action's canonical text, or the unparseable reply's error.
    pub action: String,
    /// Whether the world accepted it (shown only with feedback on).
    pub valid: bool,
    /// The world's reason when it did not.
    pub reason: Option<String>,
}

/// Everything a turn's prompt is built from.
pub struct Turn<'a> {
    /// The instruction.
    pub instruction: &'a str,
    /// 1-based step about to be taken.
    pub step: u32,
    /// Budget.
    pub max_steps: u32,
    /// Previous steps.
    pub history: &'a [PastStep],
    /// Frames as data URLs, oldest first, the current one last (the loop encodes each frame once, off the
    /// async threads, and keeps the last `history_frames` earlier ones).
    pub images: &'a [std::sync::Arc<String>],
    /// The world's text description.
    pub observation_text: Option<&'a str>,
    /// Why the previous reply could not be used, if it could not.
    pub reply_error: Option<&'a str>,
}

fn fill(template: &str, vars: &[(&str, String)]) -> String {
    let mut out = template.to_string();
    for (k, v) in vars {
        out = out.replace(&format!("{{{{{k}}}}}"), v);
    }
    out
}

/// The system prompt.
pub fn system_prompt(config: &PromptConfig) -> String {
    let note = if config.feedback { FEEDBACK_NOTE } else { "" };
    let mut vars =
        vec![("max_steps_per_move", config.max_steps_per_move.to_string()), ("feedback_note", note.to_string())];
    vars.extend(constants());
    fill(SYSTEM, &vars)
}

/// The turn's text (also what the step trace records: the prompt without images).
pub fn turn_text(config: &PromptConfig, turn: &Turn<'_>) -> String {
    // A conversation shows earlier turns as its own messages, not as a log.
    let history = if turn.history.is_empty() || config.history == HistoryLayout::Chat {
        String::new()
    } else {
        let lines: Vec<String> = turn
            .history
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let mark = match (config.feedback, s.valid) {
                    (false, _) => String::new(),
                    (true, true) => DONE_MARK.to_string(),
                    (true, false) => format!("{FAILED_MARK}{}", s.reason.as_deref().unwrap_or(NOT_POSSIBLE)),
                };
                format!("{}. {}{mark}", i + 1, s.action)
            })
            .collect();
        format!("{HISTORY_HEADING}{}\n", lines.join("\n"))
    };
    let feedback = match (config.feedback, turn.history.last()) {
        (true, Some(last)) if !last.valid => {
            format!("{LAST_FAILED}{}.\n", last.reason.as_deref().unwrap_or(NOT_POSSIBLE))
        }
        _ => String::new(),
    };
    let observation_text = match (config.observation, turn.observation_text) {
        (ObservationMode::Text | ObservationMode::Both, Some(t)) => format!("{WHAT_YOU_SEE}{t}"),
        _ => String::new(),
    };
    let error = turn.reply_error.map_or(String::new(), |e| format!("{UNUSABLE}{e}.\n"));
    fill(
        TURN,
        &[
            ("instruction", turn.instruction.to_string()),
            ("step", turn.step.to_string()),
            ("max_steps", turn.max_steps.to_string()),
            ("steps_left", turn.max_steps.saturating_sub(turn.step - 1).to_string()),
            ("history", history),
            ("feedback", feedback),
            ("observation_text", observation_text),
            ("error", error),
        ],
    )
}

/// Bytes allowed for the world's text description when estimating a prompt (the house world's longest views
/// are about a kilobyte; twice that leaves room for a busier scene).
const OBSERVATION_TEXT_ALLOWANCE_BYTES: usize = 2048;

/// An upper estimate of the tokens of the longest prompt an episode with this `instruction` and step budget can
/// send (its last step, with a full history of the longest action lines, each marked failed with a reason), at
/// three bytes of text per token, as byte-level BPE vocabularies cut English and JSON. Images are not counted:
/// their token cost depends on the model's vision encoder.
pub fn prompt_tokens_estimate(config: &PromptConfig, instruction: &str, max_steps: u32) -> u64 {
    let longest = PastStep {
        action: format!("interact_pixel(deactivate, {PIXEL}, {PIXEL})", PIXEL = praxis_envs::action::PIXEL_COORD_MAX),
        valid: false,
        reason: Some("the object is out of reach: it is more than 1.5 m away from the camera".into()),
    };
    let history = vec![longest; max_steps.saturating_sub(1) as usize];
    let observation = "x".repeat(OBSERVATION_TEXT_ALLOWANCE_BYTES);
    let turn = Turn {
        instruction,
        step: max_steps.max(1),
        max_steps,
        history: &history,
        images: &[],
        observation_text: Some(&observation),
        reply_error: Some("the reply was cut off at max_tokens"),
    };
    ((system_prompt(config).len() + turn_text(config, &turn).len()) as u64).div_ceil(3)
}

/// The messages for one turn: system, then one user message with the images (oldest first) and the text.
pub fn build_messages(config: &PromptConfig, turn: &Turn<'_>) -> (Vec<ChatMessage>, String) {
    let text = turn_text(config, turn);
    let mut parts = Vec::new();
    if config.observation != ObservationMode::Text {
        let keep = turn.images.len().saturating_sub(config.history_frames + 1);
        parts.extend(turn.images[keep..].iter().map(|url| Part::ImageUrl(std::sync::Arc::clone(url))));
    }
    parts.push(Part::Text(text.clone()));
    let messages = vec![
        ChatMessage { role: "system", parts: vec![Part::Text(system_prompt(config))] },
        ChatMessage { role: "user", parts },
    ];
    (messages, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_system_prompt_states_the_worlds_constants() {
        let text = system_prompt(&PromptConfig::default());
        for said in
            ["(30 degrees per step)", "camera tilt, 30 degrees", "Each move step is 0.25 m.", "normalised to 0-1000"]
        {
            assert!(text.contains(said), "{said:?} in\n{text}");
        }
        assert!(text.contains("up to 1.5 m away") && !text.contains("{{"), "{text}");
    }
}

//! Prompts: versioned template files, and the per-turn message builder.
//!
//! The templates live in `agent/prompts/` and are compiled in; their SHA-256 (over both files) is recorded in
//! every run manifest, so a result always names the exact prompt it was produced with.

use praxis_envs::observation::hex;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::client::{ChatMessage, Part};
pub use praxis_frames::ImageFormat;

/// The template version: bump when the templates change meaning.
pub const PROMPT_VERSION: &str = "house-v1";
const SYSTEM: &str = include_str!("../prompts/system.txt");
const TURN: &str = include_str!("../prompts/turn.txt");

/// SHA-256 over the system and turn templates.
pub fn prompt_sha256() -> String {
    let mut h = Sha256::new();
    h.update(SYSTEM.as_bytes());
    h.update([0u8]);
    h.update(TURN.as_bytes());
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
    /// Tell the model whether its last action worked, with the world's reason (VIGIL's default is off).
    pub feedback: bool,
    /// Frame encoding.
    pub image_format: ImageFormat,
    /// The navigate step cap.
    pub max_steps_per_move: u32,
}

impl Default for PromptConfig {
    fn default() -> Self {
        Self {
            observation: ObservationMode::Image,
            history_frames: 0,
            feedback: false,
            image_format: ImageFormat::Jpeg,
            max_steps_per_move: 5,
        }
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
    let note = if config.feedback { " unless it says so below each turn" } else { "" };
    fill(SYSTEM, &[("max_steps_per_move", config.max_steps_per_move.to_string()), ("feedback_note", note.to_string())])
}

/// The turn's text (also what the step trace records: the prompt without images).
pub fn turn_text(config: &PromptConfig, turn: &Turn<'_>) -> String {
    let history = if turn.history.is_empty() {
        String::new()
    } else {
        let lines: Vec<String> = turn
            .history
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let mark = match (config.feedback, s.valid) {
                    (false, _) => String::new(),
                    (true, true) => " -> done".to_string(),
                    (true, false) => format!(" -> failed: {}", s.reason.as_deref().unwrap_or("not possible")),
                };
                format!("{}. {}{mark}", i + 1, s.action)
            })
            .collect();
        format!("Your previous actions:\n{}\n", lines.join("\n"))
    };
    let feedback = match (config.feedback, turn.history.last()) {
        (true, Some(last)) if !last.valid => {
            format!("Your last action did not work: {}.\n", last.reason.as_deref().unwrap_or("not possible"))
        }
        _ => String::new(),
    };
    let observation_text = match (config.observation, turn.observation_text) {
        (ObservationMode::Text | ObservationMode::Both, Some(t)) => format!("What you see:\n{t}"),
        _ => String::new(),
    };
    let error = turn.reply_error.map_or(String::new(), |e| format!("Your last reply could not be used: {e}.\n"));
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

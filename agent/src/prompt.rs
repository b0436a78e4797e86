//! Prompts: versioned template files, and the per-turn message builder.
//!
//! The templates live in `agent/prompts/` and are compiled in; their SHA-256 (over both files) is recorded in
//! every run manifest, so a result always names the exact prompt it was produced with.

use praxis_envs::Frame;
use praxis_envs::observation::hex;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::client::{ChatMessage, Part};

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
#[serde(rename_all = "snake_case")]
pub enum ObservationMode {
    /// The camera frame.
    Image,
    /// The world's text description (language-only agents).
    Text,
    /// Both.
    Both,
}

/// How frames are encoded into data URLs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImageFormat {
    /// JPEG, quality 85, 4:2:0 (small; what most servers expect).
    Jpeg,
    /// PNG (lossless).
    Png,
}

/// Prompt settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    pub images: &'a [String],
    /// The world's text description.
    pub observation_text: Option<&'a str>,
    /// Why the previous reply could not be used, if it could not.
    pub reply_error: Option<&'a str>,
}

/// A frame encoded for the model (and the recording).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EncodedFrame {
    /// `image/jpeg` or `image/png`.
    pub mime: &'static str,
    /// The file bytes.
    pub bytes: Vec<u8>,
}

impl EncodedFrame {
    /// As a `data:` URL.
    pub fn data_url(&self) -> String {
        use base64::Engine;
        format!("data:{};base64,{}", self.mime, base64::engine::general_purpose::STANDARD.encode(&self.bytes))
    }

    /// `jpeg` or `png`, as Foxglove's CompressedImage names formats.
    pub fn format(&self) -> &'static str {
        if self.mime == "image/png" { "png" } else { "jpeg" }
    }
}

/// Encodes a frame as JPEG or PNG.
pub fn encode_frame(frame: &Frame, format: ImageFormat) -> Result<EncodedFrame, String> {
    match format {
        ImageFormat::Png => Ok(EncodedFrame { mime: "image/png", bytes: frame.to_png().map_err(|e| e.to_string())? }),
        // Quality 85 keeps 8 px labels legible.
        ImageFormat::Jpeg => encode_jpeg(frame, 85),
    }
}

/// A frame for the log only: downscaled by `scale` (a box filter; 1 keeps the size), then JPEG at `quality`.
pub fn encode_log_frame(frame: &Frame, scale: u32, quality: u8) -> Result<EncodedFrame, String> {
    let scale = scale.max(1);
    if scale == 1 {
        return encode_jpeg(frame, quality);
    }
    let (w, h) = (frame.width / scale, frame.height / scale);
    let mut rgb = Vec::with_capacity((w * h * 3) as usize);
    let n = scale * scale;
    for y in 0..h {
        for x in 0..w {
            let mut sum = [0u32; 3];
            for dy in 0..scale {
                let row = ((y * scale + dy) * frame.width + x * scale) as usize * 3;
                for px in frame.rgb[row..row + scale as usize * 3].chunks_exact(3) {
                    sum[0] += u32::from(px[0]);
                    sum[1] += u32::from(px[1]);
                    sum[2] += u32::from(px[2]);
                }
            }
            rgb.extend(sum.map(|s| ((s + n / 2) / n) as u8));
        }
    }
    encode_jpeg(&Frame { width: w, height: h, rgb }, quality)
}

fn encode_jpeg(frame: &Frame, quality: u8) -> Result<EncodedFrame, String> {
    let mut out = Vec::new();
    // 4:2:0 chroma (as cameras and most JPEGs) halves the colour work.
    let mut encoder = jpeg_encoder::Encoder::new(&mut out, quality.clamp(1, 100));
    encoder.set_sampling_factor(jpeg_encoder::SamplingFactor::F_2_2);
    let (w, h) = (
        u16::try_from(frame.width).map_err(|e| e.to_string())?,
        u16::try_from(frame.height).map_err(|e| e.to_string())?,
    );
    encoder.encode(&frame.rgb, w, h, jpeg_encoder::ColorType::Rgb).map_err(|e| e.to_string())?;
    Ok(EncodedFrame { mime: "image/jpeg", bytes: out })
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
        parts.extend(turn.images[keep..].iter().map(|url| Part::ImageUrl(url.clone())));
    }
    parts.push(Part::Text(text.clone()));
    let messages = vec![
        ChatMessage { role: "system", parts: vec![Part::Text(system_prompt(config))] },
        ChatMessage { role: "user", parts },
    ];
    (messages, text)
}

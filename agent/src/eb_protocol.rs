//! EmbodiedBench's own planner protocol (`--protocol embodiedbench`): each request as its `VLMPlanner` and
//! `RemoteModel` build it, and each reply read as its `json_to_action` reads it.
//!
//! praxis ships none of EmbodiedBench's text. The prompt of every turn is the installed planner's own
//! `process_prompt` ([`PlannerPrompts`], called through the Python bridge), the JSON schema and output templates
//! are read from the installed package once per run ([`EbTexts`]), and this module adds only the structure around
//! them, as its source (b247936) has it:
//!
//! - the messages: one user message, the frame as a PNG data URL before the text (text only when `language_only`;
//!   the text, then the frames of the last `multistep` steps; with `chat_history`, every earlier message and reply
//!   before it); some clients relabel the data URL as `image/jpeg` (its `convert_format_2gemini`);
//! - the decoding: temperature 0, 2,048 tokens, and for most clients `response_format = {type: json_schema,
//!   json_schema: {name: "embodied_planning", schema: vlm_generation_guide}}` (`llm_generation_guide` when
//!   language-only); no thinking switch, no top-p or top-k;
//! - the client, which EmbodiedBench picks by a substring of the model's name ([`EbClient::from_model_name`]);
//! - the reading: strict JSON, the ids of `executable_plan`, an empty plan ending the episode, the valid prefix of a
//!   plan whose later id is out of range, any other failure an invalid action ([`read_reply`]).

use std::fmt;
use std::sync::Arc;

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// EmbodiedBench's planner options, as its configs name them (`eb-alf.yaml`, `eb-hab.yaml`); defaults are theirs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EbOptions {
    /// Worked examples shown (the first `n_shots` of the subset's file).
    pub n_shots: usize,
    /// Keep earlier turns, the replies included, in the messages (its later prompts are then short).
    pub chat_history: bool,
    /// Text only: no frame, the language-only schema and wording.
    pub language_only: bool,
    /// Send the frames of the last N steps, after the text (0: the current frame, before the text).
    pub multistep: u32,
    /// List each executed skill with the env's feedback.
    pub env_feedback: bool,
    /// Which of EmbodiedBench's clients to reproduce (`None`: picked from the model's name, as it picks).
    pub client: Option<EbClient>,
}

impl Default for EbOptions {
    fn default() -> Self {
        Self { n_shots: 10, chat_history: false, language_only: false, multistep: 0, env_feedback: true, client: None }
    }
}

/// EmbodiedBench's OpenAI-compatible client paths (`RemoteModel`), by what they send and how they read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EbClient {
    /// Its `gpt` path: the PNG data URL as is, the schema.
    #[serde(rename = "gpt")]
    Gpt,
    /// Its Qwen2-VL-7B and Llama-3.2-11B paths: the data URL relabelled `image/jpeg`, the schema.
    #[serde(rename = "qwen2-vl-7b")]
    Qwen2Vl7b,
    /// Its Qwen2-VL-72B path: relabelled, the schema, its output template appended to the prompt, and the reply's
    /// quotes and fences rewritten before parsing.
    #[serde(rename = "qwen2-vl-72b")]
    Qwen2Vl72b,
    /// Its Llama-3.2-90B path (served by the Qwen2-VL-72B code): relabelled, the schema, the reply rewritten.
    #[serde(rename = "llama-3.2-90b")]
    Llama90b,
    /// Its InternVL2.5 paths: relabelled, no schema, the template appended, the reply rewritten.
    #[serde(rename = "internvl")]
    InternVl,
    /// Its local (lmdeploy) path, served over HTTP here: the PNG data URL, the schema.
    #[serde(rename = "local")]
    Local,
}

impl EbClient {
    /// The client EmbodiedBench's `RemoteModel.respond` picks for `model`, in its order of tests; `None` for names
    /// it refuses or sends to APIs with their own message formats (Claude, Gemini, Fireworks).
    pub fn from_model_name(model: &str) -> Option<Self> {
        let has = |s: &str| model.contains(s);
        if has("claude") || has("gemini") {
            return None;
        }
        if has("gpt") {
            return Some(Self::Gpt);
        }
        if has("Qwen2-VL-7B-Instruct") || has("Llama-3.2-11B-Vision-Instruct") {
            return Some(Self::Qwen2Vl7b);
        }
        if has("Qwen2-VL-72B-Instruct") {
            return Some(Self::Qwen2Vl72b);
        }
        if has("meta-llama/Llama-3.2-90B-Vision-Instruct") {
            return Some(Self::Llama90b);
        }
        if has("OpenGVLab/InternVL2_5-8B") || has("OpenGVLab/InternVL2_5-38B") || has("OpenGVLab/InternVL2_5-78B") {
            return Some(Self::InternVl);
        }
        None
    }

    /// The name `--protocol-args '{"client": ...}'` takes.
    pub fn as_str(self) -> &'static str {
        praxis_envs::variant_name::variant_name(&self)
    }

    /// Every client's name, for messages.
    pub const NAMES: &'static str = "gpt, qwen2-vl-7b, qwen2-vl-72b, llama-3.2-90b, internvl, local";

    /// Whether it relabels the PNG data URL as JPEG.
    pub fn relabels_as_jpeg(self) -> bool {
        !matches!(self, Self::Gpt | Self::Local)
    }

    /// Whether it sends the JSON schema.
    pub fn sends_schema(self) -> bool {
        self != Self::InternVl
    }

    /// Whether it appends its output template to the prompt (by the model's name, in EmbodiedBench).
    pub fn appends_template(self) -> bool {
        matches!(self, Self::Qwen2Vl72b | Self::InternVl)
    }

    /// Whether it rewrites the reply's quotes and fences before parsing.
    pub fn rewrites_reply(self) -> bool {
        matches!(self, Self::Qwen2Vl72b | Self::Llama90b | Self::InternVl)
    }
}

/// What praxis reads from the installed package once per run (`praxis_sims.eb_protocol.read()`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct EbTexts {
    /// The folder its prompts were read from.
    pub source: String,
    /// Its `vlm_generation_guide` and `llm_generation_guide`.
    pub generation_guide: Guides,
    /// Its output templates (`None`: `templates_error` says why they could not be read).
    pub templates: Option<Templates>,
    /// Why the templates could not be read.
    #[serde(default)]
    pub templates_error: Option<String>,
}

/// The planner's JSON schemas.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Guides {
    /// With the visual state description.
    pub vlm: Value,
    /// Language only.
    pub llm: Value,
}

/// The output templates some clients append.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Templates {
    /// With the image.
    pub vlm: String,
    /// Language only.
    pub lang: String,
}

/// One turn, as the planner's `process_prompt` takes it.
#[derive(Debug, Clone, Serialize)]
pub struct PlannerTurn<'a> {
    /// `alfred` or `habitat`.
    pub suite: &'a str,
    /// EmbodiedBench's subset name (EB-ALFRED's long_horizon subset has its own examples).
    pub subset: &'a str,
    /// The episode's skill list.
    pub actions: &'a [String],
    /// The instruction, as the env gave it.
    pub instruction: &'a str,
    /// Each executed skill's id and the env's feedback, in order.
    pub history: &'a [(u32, String)],
}

/// Why the planner's text could not be had.
#[derive(Debug, thiserror::Error)]
#[error("EmbodiedBench's planner could not build the prompt: {0}")]
pub struct PlannerError(pub String);

/// The installed planner's `process_prompt`, as the CLI provides it (through the Python bridge).
pub trait PlannerPrompts: Send + Sync {
    /// The prompt's text for this turn.
    fn prompt(&self, turn: &PlannerTurn<'_>) -> Result<String, PlannerError>;
}

/// The protocol for a run: the options, the client, the texts and the planner.
pub struct EmbodiedBench {
    /// The options.
    pub options: EbOptions,
    /// The client reproduced.
    pub client: EbClient,
    /// The schemas and templates.
    pub texts: EbTexts,
    /// SHA-256 over every file the text comes from.
    pub sha256: String,
    /// The planner's prompts.
    pub prompts: Arc<dyn PlannerPrompts>,
}

impl fmt::Debug for EmbodiedBench {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("EmbodiedBench")
            .field("options", &self.options)
            .field("client", &self.client)
            .field("sha256", &self.sha256)
            .finish_non_exhaustive()
    }
}

impl EmbodiedBench {
    /// The `response_format` its client sends (`None`: it sends none).
    pub fn response_format(&self) -> Option<Value> {
        self.client.sends_schema().then(|| {
            let guides = &self.texts.generation_guide;
            let schema = if self.options.language_only { &guides.llm } else { &guides.vlm };
            serde_json::json!({"type": "json_schema", "json_schema": {"name": "embodied_planning", "schema": schema}})
        })
    }

    /// The template its client appends to the prompt, if any.
    pub fn template(&self) -> Option<&str> {
        let t = self.texts.templates.as_ref().filter(|_| self.client.appends_template())?;
        Some(if self.options.language_only { &t.lang } else { &t.vlm })
    }

    /// The record of it for the run manifest.
    pub fn record(&self) -> Protocol {
        Protocol::Embodiedbench(Box::new(EbRecord {
            options: EbOptions { client: Some(self.client), ..self.options.clone() },
            sha256: self.sha256.clone(),
            source: self.texts.source.clone(),
        }))
    }
}

/// Which protocol a run speaks, as its manifest records it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "name")]
pub enum Protocol {
    /// praxis's own prompts and reading.
    #[default]
    Praxis,
    /// EmbodiedBench's planner.
    Embodiedbench(Box<EbRecord>),
    /// VIGIL's own prompt text, from its install.
    Vigil(Box<crate::vigil_protocol::VigilRecord>),
}

/// What a run records of EmbodiedBench's planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EbRecord {
    /// Its options, the client included.
    pub options: EbOptions,
    /// SHA-256 over every file its text comes from.
    pub sha256: String,
    /// Where the text was read from.
    pub source: String,
}

impl Protocol {
    /// praxis's own.
    pub fn is_praxis(&self) -> bool {
        *self == Self::Praxis
    }
}

/// What a reply is, by EmbodiedBench's `json_to_action`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EbReading {
    /// Run these ids in order (a plan cut at its first id out of range, when that is not the first).
    Plan(Vec<u32>),
    /// An empty plan: the episode ends.
    Empty,
    /// No action (its -1): an invalid action, and a new turn. `json_error` is whether it counts as an output
    /// error (JSON that does not parse, or a plan of the wrong shape; not a first id out of range).
    Invalid {
        /// Why.
        why: String,
        /// Its `output_json_error`.
        json_error: bool,
    },
}

/// A reply's content as `client` returns it to the planner (some rewrite quotes and fences).
pub fn client_text(content: &str, client: EbClient) -> String {
    if client.rewrites_reply() {
        content.replace('\'', "\"").replace("\"s ", "'s ").replace("```json", "").replace("```", "")
    } else {
        content.to_string()
    }
}

/// Reads a reply's content as EmbodiedBench's planner does, after its client's rewriting.
pub fn read_reply(content: Option<&str>, actions: usize, client: EbClient) -> EbReading {
    let invalid = |why: String| EbReading::Invalid { why, json_error: true };
    let Some(content) = content else { return invalid("the reply has no text content".into()) };
    let text = client_text(content, client);
    let value: Value = match serde_json::from_str(&text) {
        Ok(v) => v,
        Err(e) => return invalid(format!("the reply is not JSON ({e})")),
    };
    let Some(plan) = value.get("executable_plan").and_then(Value::as_array) else {
        return invalid("the reply has no executable_plan list".into());
    };
    let mut ids = Vec::new();
    for (i, step) in plan.iter().enumerate() {
        let Some(id) = step.get("action_id") else {
            return invalid(format!("step {} of executable_plan has no action_id", i + 1));
        };
        // Python compares ints (and floats) with the list's length; praxis steps by an integer id only.
        let Some(id) = id.as_i64() else {
            return invalid(format!("step {} of executable_plan has action_id {id}, not an integer", i + 1));
        };
        if id < 0 || id as u64 >= actions as u64 {
            if i == 0 {
                let why = format!("the first action_id, {id}, is outside 0 to {}", actions.saturating_sub(1));
                return EbReading::Invalid { why, json_error: false };
            }
            break;
        }
        ids.push(id as u32);
    }
    if plan.is_empty() { EbReading::Empty } else { EbReading::Plan(ids) }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn plan(ids: &str) -> String {
        format!(r#"{{"visual_state_description": "x", "executable_plan": [{ids}]}}"#)
    }

    #[test]
    fn replies_are_read_by_its_rules() {
        let c = EbClient::Gpt;
        let step = |id: &str| format!(r#"{{"action_id": {id}, "action_name": "n"}}"#);
        assert_eq!(read_reply(Some(&plan(&step("3"))), 5, c), EbReading::Plan(vec![3]));
        assert_eq!(read_reply(Some(&plan("")), 5, c), EbReading::Empty);
        // The valid prefix of a plan whose later id is out of range; a first id out of range is -1, no JSON error.
        let two = format!("{}, {}, {}", step("1"), step("9"), step("2"));
        assert_eq!(read_reply(Some(&plan(&two)), 5, c), EbReading::Plan(vec![1]));
        assert!(matches!(read_reply(Some(&plan(&step("-1"))), 5, c), EbReading::Invalid { json_error: false, .. }));
        // Strict JSON: a fence or a prefix is an output error, unless the client rewrites replies.
        let fenced = format!("```json\n{}\n```", plan(&step("2")));
        assert!(matches!(read_reply(Some(&fenced), 5, c), EbReading::Invalid { json_error: true, .. }));
        assert_eq!(read_reply(Some(&fenced), 5, EbClient::Qwen2Vl72b), EbReading::Plan(vec![2]));
        let single = "{'executable_plan': [{'action_id': 4, 'action_name': 'n'}]}";
        assert_eq!(read_reply(Some(single), 5, EbClient::InternVl), EbReading::Plan(vec![4]));
        assert!(matches!(read_reply(None, 5, c), EbReading::Invalid { json_error: true, .. }));
        assert!(matches!(read_reply(Some(&plan(&step("\"2\""))), 5, c), EbReading::Invalid { json_error: true, .. }));
    }

    #[test]
    fn the_client_is_picked_by_the_model_name_as_embodiedbench_picks_it() {
        assert_eq!(EbClient::from_model_name("gpt-4o-mini"), Some(EbClient::Gpt));
        assert_eq!(EbClient::from_model_name("Qwen/Qwen2-VL-7B-Instruct"), Some(EbClient::Qwen2Vl7b));
        assert_eq!(EbClient::from_model_name("Qwen/Qwen2-VL-72B-Instruct"), Some(EbClient::Qwen2Vl72b));
        assert_eq!(EbClient::from_model_name("OpenGVLab/InternVL2_5-38B"), Some(EbClient::InternVl));
        assert_eq!(EbClient::from_model_name("capek-0.5"), None);
        assert_eq!(EbClient::from_model_name("claude-3-5-sonnet"), None);
        assert_eq!(EbClient::Qwen2Vl72b.as_str(), "qwen2-vl-72b");
    }
}

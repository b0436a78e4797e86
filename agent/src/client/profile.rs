//! Server dialects: what each OpenAI-compatible server wants in the request body.

use praxis_envs::action::{
    MAX_NAVIGATE_STEPS, MOVE_STEP_METRES, PIXEL_COORD_MAX, TILT_STEP_DEGREES, TURN_STEP_DEGREES,
};
use praxis_envs::{Direction, ReportStatus, Verb};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::{ChatRequest, Part};

/// A server's dialect.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum ServerProfile {
    /// vLLM: `tool_choice` needs `--enable-auto-tool-choice`, so praxis sends none; reads `reasoning`.
    Vllm,
    /// SGLang.
    Sglang,
    /// llama.cpp's llama-server: `tool_choice` as a string.
    #[cfg_attr(feature = "clap", value(alias = "llama.cpp", alias = "llama-server"))]
    #[serde(alias = "llama.cpp", alias = "llama-server")]
    Llamacpp,
    /// Ollama: no `tool_choice`, no `top_k`; temperature and top_p always sent (it defaults them to 1.0).
    Ollama,
    /// Hosted OpenAI-compatible APIs: no `top_k`, no `chat_template_kwargs`.
    Openai,
}

impl ServerProfile {
    /// Parses a profile name.
    pub fn parse(name: &str) -> Option<Self> {
        praxis_envs::variant_name::from_variant_name(&name.to_ascii_lowercase())
    }

    /// The name.
    pub fn as_str(self) -> &'static str {
        praxis_envs::variant_name::variant_name(&self)
    }

    /// The JSON body for `POST {base}/chat/completions`, serialised straight from the request. No `Value` tree is
    /// built: each frame's data URL (~80 KB) is written into the body once instead of being copied into a tree,
    /// out again, and freed, on every step.
    pub fn body_bytes(self, model: &str, request: &ChatRequest) -> Result<Vec<u8>, serde_json::Error> {
        let images: usize = request
            .messages
            .iter()
            .flat_map(|m| &m.parts)
            .map(|p| if let Part::ImageUrl(u) = p { u.len() } else { 0 })
            .sum();
        // The URLs dominate; 16 KiB covers the prompt text and the tool schema, so the buffer rarely regrows.
        let mut out = Vec::with_capacity(images + 16 * 1024);
        serde_json::to_writer(&mut out, &self.body_of(model, request))?;
        Ok(out)
    }

    /// What each dialect is sent.
    fn body_of<'a>(self, model: &'a str, request: &'a ChatRequest) -> Body<'a> {
        let s = &request.sampling;
        let extras = matches!(self, Self::Vllm | Self::Sglang | Self::Llamacpp);
        let tokens = request.record_tokens;
        Body {
            chat_template_kwargs: s
                .enable_thinking
                .filter(|_| extras)
                .map(|enable_thinking| TemplateKwargs { enable_thinking }),
            logprobs: tokens.then_some(true),
            max_tokens: s.max_tokens,
            messages: request.messages.iter().map(|m| Message { role: m.role, content: Content(&m.parts) }).collect(),
            model,
            response_format: request.plan_format.as_deref().or(request.response_schema.then(|| &*CALL_FORMAT)),
            return_prompt_token_ids: (tokens && self == Self::Sglang).then_some(true),
            return_token_ids: (tokens && matches!(self, Self::Vllm | Self::Sglang)).then_some(true),
            seed: request.seed,
            stop: (!s.stop.is_empty()).then_some(s.stop.as_slice()),
            temperature: s.temperature,
            tool_choice: (request.tools && self == Self::Llamacpp).then_some("auto"),
            tools: request.tools.then(|| &*TOOL_SCHEMA),
            top_k: s.top_k.filter(|_| extras),
            // llama-server gives logprobs only with at least one alternative asked for.
            top_logprobs: (tokens && self == Self::Llamacpp).then_some(1),
            top_p: s.top_p,
        }
    }
}

/// The request body. Fields are in alphabetical order, as `serde_json`'s map writes keys, so the bytes are those
/// of the same body built as a `Value`.
#[derive(Serialize)]
struct Body<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    chat_template_kwargs: Option<TemplateKwargs>,
    #[serde(skip_serializing_if = "Option::is_none")]
    logprobs: Option<bool>,
    max_tokens: u32,
    messages: Vec<Message<'a>>,
    model: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    response_format: Option<&'a Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    return_prompt_token_ids: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    return_token_ids: Option<bool>,
    seed: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    stop: Option<&'a [String]>,
    temperature: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    tool_choice: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    tools: Option<&'static Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    top_k: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    top_logprobs: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    top_p: Option<f64>,
}

#[derive(Serialize)]
struct TemplateKwargs {
    enable_thinking: bool,
}

#[derive(Serialize)]
struct Message<'a> {
    content: Content<'a>,
    role: &'a str,
}

/// A message's content: one string when it is all text (joined by newlines), else a list of typed parts.
struct Content<'a>(&'a [Part]);

impl Serialize for Content<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        if self.0.iter().all(|p| matches!(p, Part::Text(_))) {
            let texts: Vec<&str> =
                self.0.iter().filter_map(|p| if let Part::Text(t) = p { Some(t.as_str()) } else { None }).collect();
            return serializer.serialize_str(&texts.join("\n"));
        }
        let mut seq = serializer.serialize_seq(Some(self.0.len()))?;
        for part in self.0 {
            match part {
                Part::Text(text) | Part::TypedText(text) => seq.serialize_element(&TextPart { text, kind: "text" })?,
                Part::ImageUrl(url) => {
                    seq.serialize_element(&ImagePart { image_url: ImageUrl { url }, kind: "image_url" })?
                }
            }
        }
        seq.end()
    }
}

#[derive(Serialize)]
struct TextPart<'a> {
    text: &'a str,
    #[serde(rename = "type")]
    kind: &'static str,
}

#[derive(Serialize)]
struct ImagePart<'a> {
    image_url: ImageUrl<'a>,
    #[serde(rename = "type")]
    kind: &'static str,
}

#[derive(Serialize)]
struct ImageUrl<'a> {
    url: &'a str,
}

/// Built once: the schema is the same for every request.
static TOOL_SCHEMA: std::sync::LazyLock<Value> = std::sync::LazyLock::new(tool_schema);

/// Built once, as the tool schema is.
static CALL_FORMAT: std::sync::LazyLock<Value> = std::sync::LazyLock::new(
    || json!({"type": "json_schema", "json_schema": {"name": "praxis_call", "strict": true, "schema": call_schema()}}),
);

/// The JSON schema of one call, `{"name": ..., "arguments": {...}}`, as the reply parser reads it from text. It is
/// written for grammar-constrained decoding (llama.cpp, vLLM, SGLang turn it into a grammar): every string is an
/// enum or a bounded pattern and every number is a bounded integer, so even a model with random weights is held to
/// a call that ends, and no property may be added. The answer is plain ASCII words: with any string allowed,
/// llama-server's grammar lets through bytes its own reply parser then refuses (HTTP 500, 6 replies in 200 of the
/// random-weights test model), and an answer is "yes", "no" or a short phrase.
pub fn call_schema() -> Value {
    let call = |name: &str, properties: Value, required: Value| {
        json!({"type": "object", "properties": {
            "name": {"type": "string", "enum": [name]},
            "arguments": {"type": "object", "properties": properties, "required": required,
                "additionalProperties": false}
        }, "required": ["name", "arguments"], "additionalProperties": false})
    };
    let pixel = json!({"type": "integer", "minimum": 0, "maximum": PIXEL_COORD_MAX as u32});
    json!({"anyOf": [
        call("navigate", json!({
            "direction": {"type": "string", "enum": directions()},
            "steps": {"type": "integer", "minimum": 1, "maximum": MAX_NAVIGATE_STEPS}
        }), json!(["direction", "steps"])),
        call("interact_pixel", json!({
            "verb": {"type": "string", "enum": verbs()},
            "x": pixel, "y": pixel
        }), json!(["verb", "x", "y"])),
        call("report", json!({
            "status": {"type": "string", "enum": statuses()},
            "answer": {"type": "string", "pattern": "^[A-Za-z0-9 ,.'-]{0,80}$"}
        }), json!(["status"]))
    ]})
}

/// The tool schema for the action language: its words, bounds and units from the action language's own constants
/// (the ones the system prompt states), and inside the prompt's hash ([`crate::prompt::prompt_sha256`]).
pub fn tool_schema() -> Value {
    let navigate = format!(
        "Move {MOVE_STEP_METRES} m per step (forward, backward, left, right), turn {TURN_STEP_DEGREES} degrees per \
         step (turn_left, turn_right), or tilt the camera {TILT_STEP_DEGREES} degrees per step (look_up, look_down)."
    );
    let pixel = format!(
        "Act on the object shown at a pixel. x and y are image coordinates normalised to 0-{PIXEL_COORD_MAX} (x from \
         the left edge, y from the top)."
    );
    let max = PIXEL_COORD_MAX as u32;
    json!([
        {"type": "function", "function": {
            "name": "navigate",
            "description": navigate,
            "parameters": {"type": "object", "properties": {
                "direction": {"type": "string", "enum": directions()},
                "steps": {"type": "integer", "minimum": 1, "maximum": MAX_NAVIGATE_STEPS}
            }, "required": ["direction", "steps"]}
        }},
        {"type": "function", "function": {
            "name": "interact_pixel",
            "description": pixel,
            "parameters": {"type": "object", "properties": {
                "verb": {"type": "string", "enum": verbs()},
                "x": {"type": "number", "minimum": 0, "maximum": max},
                "y": {"type": "number", "minimum": 0, "maximum": max}
            }, "required": ["verb", "x", "y"]}
        }},
        {"type": "function", "function": {
            "name": "report",
            "description": "End the episode: success when the task is done, failure when it cannot be done. Give a short answer for questions.",
            "parameters": {"type": "object", "properties": {
                "status": {"type": "string", "enum": statuses()},
                "answer": {"type": "string"}
            }, "required": ["status"]}
        }}
    ])
}

/// The navigate directions, in the action language's order.
fn directions() -> Vec<&'static str> {
    Direction::ALL.iter().map(|d| d.as_str()).collect()
}

/// The verbs a function call offers: all but `slice`, which no VIGIL task needs (the skill interface's slice skills
/// use it).
fn verbs() -> Vec<&'static str> {
    Verb::ALL.iter().filter(|v| **v != Verb::Slice).map(|v| v.as_str()).collect()
}

/// A report's statuses.
fn statuses() -> Vec<&'static str> {
    ReportStatus::ALL.iter().map(|s| s.as_str()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::client::{ChatMessage, Sampling};

    fn request(tools: bool, stop: Vec<String>) -> ChatRequest {
        ChatRequest {
            messages: vec![
                ChatMessage { role: "system", parts: vec![Part::Text("act".into()), Part::Text("well".into())] },
                ChatMessage {
                    role: "user",
                    parts: vec![
                        Part::ImageUrl(std::sync::Arc::new("data:image/jpeg;base64,AAAA".into())),
                        Part::Text("go \"on\"".into()),
                    ],
                },
            ],
            tools,
            response_schema: false,
            plan_format: None,
            sampling: Sampling { stop, ..Sampling::default() },
            seed: 7,
            episode_id: "e".into(),
            step: 1,
            record_tokens: false,
        }
    }

    #[test]
    fn the_body_is_written_as_the_same_body_built_as_a_value_would_be() {
        // The body as a JSON value per dialect, written the way serde_json writes a map (keys sorted): the bytes
        // sent must be exactly these.
        let messages = json!([
            {"role": "system", "content": "act\nwell"},
            {"role": "user", "content": [
                {"type": "image_url", "image_url": {"url": "data:image/jpeg;base64,AAAA"}},
                {"type": "text", "text": "go \"on\""}
            ]}
        ]);
        let common = |tools: bool, stop: bool| {
            let mut v = json!({"model": "m", "messages": messages, "temperature": 0.7, "top_p": 0.95,
                "max_tokens": 16_384, "seed": 7});
            if stop {
                v["stop"] = json!(["</s>"]);
            }
            if tools {
                v["tools"] = tool_schema();
            }
            v
        };
        for profile in [
            ServerProfile::Vllm,
            ServerProfile::Sglang,
            ServerProfile::Llamacpp,
            ServerProfile::Ollama,
            ServerProfile::Openai,
        ] {
            for (tools, stop) in [(true, false), (false, true)] {
                let mut want = common(tools, stop);
                if matches!(profile, ServerProfile::Vllm | ServerProfile::Sglang | ServerProfile::Llamacpp) {
                    want["top_k"] = json!(20);
                    want["chat_template_kwargs"] = json!({"enable_thinking": true});
                }
                if tools && profile == ServerProfile::Llamacpp {
                    want["tool_choice"] = json!("auto");
                }
                let stop = if stop { vec!["</s>".to_string()] } else { Vec::new() };
                let got = profile.body_bytes("m", &request(tools, stop)).unwrap();
                assert_eq!(
                    String::from_utf8(got).unwrap(),
                    serde_json::to_string(&want).unwrap(),
                    "{profile:?}, tools {tools}"
                );
            }
        }
    }

    /// The fields `--record-tokens` adds, per dialect, as each server's source names them (see `tokens.rs`).
    #[test]
    fn recording_tokens_asks_each_dialect_for_its_own_token_fields() {
        let mut req = request(false, Vec::new());
        req.record_tokens = true;
        let asked = |profile: ServerProfile, req: &ChatRequest| {
            let body: Value = serde_json::from_slice(&profile.body_bytes("m", req).unwrap()).unwrap();
            let keys = ["logprobs", "return_prompt_token_ids", "return_token_ids", "top_logprobs"];
            keys.iter().filter(|k| body.get(**k).is_some()).map(|k| format!("{k}={}", body[*k])).collect::<Vec<_>>()
        };
        assert_eq!(asked(ServerProfile::Vllm, &req), ["logprobs=true", "return_token_ids=true"]);
        assert_eq!(
            asked(ServerProfile::Sglang, &req),
            ["logprobs=true", "return_prompt_token_ids=true", "return_token_ids=true"]
        );
        assert_eq!(asked(ServerProfile::Llamacpp, &req), ["logprobs=true", "top_logprobs=1"]);
        req.record_tokens = false;
        assert!(asked(ServerProfile::Vllm, &req).is_empty() && asked(ServerProfile::Llamacpp, &req).is_empty());
    }

    #[test]
    fn a_response_schema_goes_out_as_response_format_and_holds_every_call_to_bounded_values() {
        let mut req = request(false, Vec::new());
        req.response_schema = true;
        let body: Value = serde_json::from_slice(&ServerProfile::Llamacpp.body_bytes("m", &req).unwrap()).unwrap();
        assert_eq!(body["response_format"]["type"], "json_schema");
        assert_eq!(body["response_format"]["json_schema"]["schema"], call_schema());
        assert!(body.get("tools").is_none() && body.get("tool_choice").is_none());
        // Grammar-friendly: every leaf is an enum, a bounded integer or a bounded pattern, so decoding ends.
        fn leaves(v: &Value, out: &mut Vec<Value>) {
            match v.get("properties").and_then(Value::as_object) {
                Some(props) => props.values().for_each(|p| leaves(p, out)),
                None => match v.get("anyOf").and_then(Value::as_array) {
                    Some(options) => options.iter().for_each(|o| leaves(o, out)),
                    None => out.push(v.clone()),
                },
            }
        }
        let mut all = Vec::new();
        leaves(&call_schema(), &mut all);
        assert_eq!(all.len(), 3 + 2 + 3 + 2, "three names, then navigate's, interact_pixel's and report's arguments");
        for leaf in all {
            let bounded = leaf.get("enum").is_some()
                || leaf["type"] == "integer" && leaf.get("minimum").is_some() && leaf.get("maximum").is_some()
                || leaf["pattern"].as_str().is_some_and(|p| p.ends_with("{0,80}$"));
            assert!(bounded, "{leaf}");
        }
    }
}

//! Server dialects: what each OpenAI-compatible server wants in the request body.

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::{ChatRequest, Part};

/// A server's dialect.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ServerProfile {
    /// vLLM: `tool_choice` needs `--enable-auto-tool-choice`, so praxis sends none; reads `reasoning`.
    Vllm,
    /// SGLang.
    Sglang,
    /// llama.cpp's llama-server: `tool_choice` as a string.
    Llamacpp,
    /// Ollama: no `tool_choice`, no `top_k`; temperature and top_p always sent (it defaults them to 1.0).
    Ollama,
    /// Hosted OpenAI-compatible APIs: no `top_k`, no `chat_template_kwargs`.
    Openai,
}

impl ServerProfile {
    /// Parses a profile name.
    pub fn parse(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "vllm" => Some(Self::Vllm),
            "sglang" => Some(Self::Sglang),
            "llamacpp" | "llama.cpp" | "llama-server" => Some(Self::Llamacpp),
            "ollama" => Some(Self::Ollama),
            "openai" => Some(Self::Openai),
            _ => None,
        }
    }

    /// The name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Vllm => "vllm",
            Self::Sglang => "sglang",
            Self::Llamacpp => "llamacpp",
            Self::Ollama => "ollama",
            Self::Openai => "openai",
        }
    }

    /// The JSON body for `POST {base}/chat/completions`.
    pub fn body(self, model: &str, request: &ChatRequest) -> Value {
        let messages: Vec<Value> = request
            .messages
            .iter()
            .map(|m| {
                let only_text = m.parts.iter().all(|p| matches!(p, Part::Text(_)));
                let content = if only_text {
                    let text: Vec<&str> = m
                        .parts
                        .iter()
                        .filter_map(|p| if let Part::Text(t) = p { Some(t.as_str()) } else { None })
                        .collect();
                    Value::String(text.join("\n"))
                } else {
                    Value::Array(
                        m.parts
                            .iter()
                            .map(|p| match p {
                                Part::Text(t) => json!({"type": "text", "text": t}),
                                Part::ImageUrl(url) => json!({"type": "image_url", "image_url": {"url": url}}),
                            })
                            .collect(),
                    )
                };
                json!({"role": m.role, "content": content})
            })
            .collect();
        let s = &request.sampling;
        let mut obj = serde_json::Map::new();
        obj.insert("model".into(), json!(model));
        obj.insert("messages".into(), Value::Array(messages));
        obj.insert("temperature".into(), json!(s.temperature));
        obj.insert("top_p".into(), json!(s.top_p));
        obj.insert("max_tokens".into(), json!(s.max_tokens));
        obj.insert("seed".into(), json!(request.seed));
        if !s.stop.is_empty() {
            obj.insert("stop".into(), json!(s.stop));
        }
        if let Some(k) = s.top_k
            && matches!(self, Self::Vllm | Self::Sglang | Self::Llamacpp)
        {
            obj.insert("top_k".into(), json!(k));
        }
        if let Some(thinking) = s.enable_thinking
            && matches!(self, Self::Vllm | Self::Sglang | Self::Llamacpp)
        {
            obj.insert("chat_template_kwargs".into(), json!({"enable_thinking": thinking}));
        }
        if request.tools {
            obj.insert("tools".into(), tool_schema());
            if self == Self::Llamacpp {
                obj.insert("tool_choice".into(), json!("auto"));
            }
        }
        Value::Object(obj)
    }
}

/// The tool schema for the action language.
pub fn tool_schema() -> Value {
    json!([
        {"type": "function", "function": {
            "name": "navigate",
            "description": "Move 0.25 m per step (forward, backward, left, right), turn 30 degrees per step (turn_left, turn_right), or tilt the camera 30 degrees per step (look_up, look_down).",
            "parameters": {"type": "object", "properties": {
                "direction": {"type": "string", "enum": ["forward", "backward", "left", "right", "turn_left", "turn_right", "look_up", "look_down"]},
                "steps": {"type": "integer", "minimum": 1, "maximum": 5}
            }, "required": ["direction", "steps"]}
        }},
        {"type": "function", "function": {
            "name": "interact_pixel",
            "description": "Act on the object shown at a pixel. x and y are image coordinates normalised to 0-1000 (x from the left edge, y from the top).",
            "parameters": {"type": "object", "properties": {
                "verb": {"type": "string", "enum": ["pick", "place", "open", "close", "activate", "deactivate"]},
                "x": {"type": "number", "minimum": 0, "maximum": 1000},
                "y": {"type": "number", "minimum": 0, "maximum": 1000}
            }, "required": ["verb", "x", "y"]}
        }},
        {"type": "function", "function": {
            "name": "report",
            "description": "End the episode: success when the task is done, failure when it cannot be done. Give a short answer for questions.",
            "parameters": {"type": "object", "properties": {
                "status": {"type": "string", "enum": ["success", "failure"]},
                "answer": {"type": "string"}
            }, "required": ["status"]}
        }}
    ])
}

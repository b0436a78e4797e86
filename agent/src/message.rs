//! The assistant message as OpenAI-compatible servers return it, tolerant of their dialects.

use serde::{Deserialize, Deserializer, Serialize};

/// `choices[0].message` of a chat-completions reply.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AssistantMessage {
    /// Text content; `null` when the model only called tools. Servers that send a list of parts are flattened.
    #[serde(default, deserialize_with = "content_text")]
    pub content: Option<String>,
    /// Native tool calls, in order.
    #[serde(default, deserialize_with = "null_as_empty", skip_serializing_if = "Vec::is_empty")]
    pub tool_calls: Vec<ToolCall>,
    /// Reasoning text as vLLM (recent) and Ollama name it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reasoning: Option<String>,
    /// Reasoning text as SGLang, llama.cpp and older vLLM name it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reasoning_content: Option<String>,
    /// The reply as the model generated it, when the server's token record spells it out (llama-server's logprob
    /// bytes, with `--record-tokens`): servers trim the content they return, and a conversation that sends the
    /// trimmed text back is no longer the one the model continued. Not part of the wire format.
    #[serde(skip)]
    pub generated: Option<String>,
}

/// One native tool call.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ToolCall {
    /// Server-assigned id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<String>,
    /// The function and its arguments.
    pub function: FunctionCall,
}

/// A function name with its arguments.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FunctionCall {
    /// Function name.
    #[serde(default)]
    pub name: String,
    /// A JSON string per the OpenAI spec; some servers (Ollama) send an object instead. Both are accepted.
    #[serde(default)]
    pub arguments: serde_json::Value,
}

impl AssistantMessage {
    /// A text-only message.
    pub fn text(content: &str) -> Self {
        Self { content: Some(content.to_string()), ..Self::default() }
    }

    /// The reasoning field, whichever name the server used.
    pub fn reasoning_field(&self) -> Option<&str> {
        self.reasoning.as_deref().or(self.reasoning_content.as_deref()).filter(|s| !s.trim().is_empty())
    }
}

fn null_as_empty<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<ToolCall>, D::Error> {
    Ok(Option::<Vec<ToolCall>>::deserialize(d)?.unwrap_or_default())
}

fn content_text<'de, D: Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    let value = Option::<serde_json::Value>::deserialize(d)?;
    Ok(match value {
        None | Some(serde_json::Value::Null) => None,
        Some(serde_json::Value::String(s)) => Some(s),
        Some(serde_json::Value::Array(parts)) => {
            let text: Vec<&str> = parts.iter().filter_map(|p| p.get("text").and_then(|t| t.as_str())).collect();
            Some(text.join(""))
        }
        Some(other) => Some(other.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dialects_deserialise() {
        let m: AssistantMessage = serde_json::from_str(
            r#"{"role":"assistant","content":null,"reasoning":"hmm","tool_calls":[{"id":"c1","type":"function","function":{"name":"navigate","arguments":"{\"direction\":\"forward\",\"steps\":2}"}}]}"#,
        )
        .unwrap();
        assert_eq!(m.content, None);
        assert_eq!(m.tool_calls.len(), 1);
        assert_eq!(m.reasoning_field(), Some("hmm"));
        let m: AssistantMessage =
            serde_json::from_str(r#"{"content":[{"type":"text","text":"a"},{"type":"text","text":"b"}],"tool_calls":null,"reasoning_content":"r"}"#)
                .unwrap();
        assert_eq!(m.content.as_deref(), Some("ab"));
        assert_eq!(m.reasoning_field(), Some("r"));
    }
}

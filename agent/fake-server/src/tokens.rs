//! The fake's tokens mode: when a request asks for token ids, the 200 replies carry them in the fields of the
//! dialect that asked (field names and shapes from each server's source: vLLM's `vllm/entrypoints/openai/
//! protocol.py`, SGLang's `python/sglang/srt/entrypoints/openai/protocol.py`, llama.cpp's `tools/server`), and the
//! llama-server endpoints `/apply-template`, `/tokenize` and `/detokenize` answer as llama-server's do.
//!
//! It is a fake tokenizer and template, deterministic and simple enough to check by hand: every byte is its own
//! id (0–255); `<|im_start|>` is 256 and `<|im_end|>` 257 (the end of a turn, sampled last); an image is 64
//! placeholder ids 258 in vLLM's and SGLang's prompt ids, and llama-server's media marker in its template. The
//! template is ChatML. With `rewrite_history` it drops the `<think>…</think>` of earlier assistant messages, as
//! Qwen3's template does, so the append-only check has a rewrite to find. Logprobs are in (-5, 0), a hash of the id
//! and its place.

use serde::Deserialize;
use serde_json::{Value, json};
use sha2::{Digest, Sha256};

/// Start of a message.
pub const IM_START: u32 = 256;
/// End of a message, and the last sampled token of a reply.
pub const IM_END: u32 = 257;
/// vLLM's and SGLang's placeholder id for one image token.
pub const IMAGE_PAD: u32 = 258;
/// Placeholder tokens per image.
pub const IMAGE_TOKENS: usize = 64;
/// llama-server's media marker (mtmd's default).
pub const MEDIA_MARKER: &str = "<__media__>";

/// How the fake's template renders a conversation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FakeTokens {
    /// Drop the reasoning of earlier assistant messages (Qwen3's template does).
    pub rewrite_history: bool,
    /// Answer as a server that knows no token fields (vLLM before 0.10.2 ignores `return_token_ids`).
    pub ignore_requests: bool,
}

/// The token fields a request asks for, by dialect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Asked {
    /// `return_token_ids` (vLLM).
    Vllm,
    /// `return_prompt_token_ids` with `return_token_ids` (SGLang).
    Sglang,
    /// `logprobs` with `top_logprobs` (llama-server: ids in the logprob entries).
    Llamacpp,
}

#[derive(Deserialize)]
struct Ask {
    #[serde(default)]
    logprobs: Option<bool>,
    #[serde(default)]
    top_logprobs: Option<u32>,
    #[serde(default)]
    return_token_ids: Option<bool>,
    #[serde(default)]
    return_prompt_token_ids: Option<bool>,
}

/// What `body` asks for, if it asks for tokens; `Err` when it is not a JSON object.
pub fn asked(body: &[u8]) -> Result<Option<Asked>, serde_json::Error> {
    let ask: Ask = serde_json::from_slice(body)?;
    Ok(match (ask.return_prompt_token_ids, ask.return_token_ids, ask.logprobs, ask.top_logprobs) {
        (Some(true), Some(true), _, _) => Some(Asked::Sglang),
        (_, Some(true), _, _) => Some(Asked::Vllm),
        (_, _, Some(true), Some(n)) if n > 0 => Some(Asked::Llamacpp),
        _ => None,
    })
}

/// The template's text of `request`'s messages, with the generation prompt; images as `image` says.
fn template(request: &Value, options: FakeTokens, image: &str) -> String {
    let messages = request["messages"].as_array().cloned().unwrap_or_default();
    let last_user = messages.iter().rposition(|m| m["role"] == "user").unwrap_or(0);
    let mut out = String::new();
    for (i, m) in messages.iter().enumerate() {
        let role = m["role"].as_str().unwrap_or("user");
        let mut content = match &m["content"] {
            Value::String(s) => s.clone(),
            Value::Array(parts) => parts
                .iter()
                .map(|p| match p["type"].as_str() {
                    Some("image_url") => image.to_string(),
                    _ => p["text"].as_str().unwrap_or_default().to_string(),
                })
                .collect(),
            _ => String::new(),
        };
        if options.rewrite_history
            && role == "assistant"
            && i < last_user
            && let Some(end) = content.find("</think>")
        {
            content = content[end + "</think>".len()..].trim_start().to_string();
        }
        out.push_str(&format!("<|im_start|>{role}\n{content}<|im_end|>\n"));
    }
    out.push_str("<|im_start|>assistant\n");
    out
}

/// The fake tokenizer: specials (when `special`), else one id per byte.
pub fn tokenize(text: &str, special: bool) -> Vec<u32> {
    let mut ids = Vec::with_capacity(text.len());
    let mut rest = text;
    while !rest.is_empty() {
        if special && let Some(r) = rest.strip_prefix("<|im_start|>") {
            ids.push(IM_START);
            rest = r;
        } else if special && let Some(r) = rest.strip_prefix("<|im_end|>") {
            ids.push(IM_END);
            rest = r;
        } else {
            let c = rest.chars().next().map_or(1, char::len_utf8);
            ids.extend(rest.as_bytes()[..c].iter().map(|b| u32::from(*b)));
            rest = &rest[c..];
        }
    }
    ids
}

/// The text of `ids` (llama-server's `/detokenize`): specials written out.
pub fn detokenize(ids: &[u32]) -> String {
    let mut bytes = Vec::new();
    for id in ids {
        match *id {
            IM_START => bytes.extend_from_slice(b"<|im_start|>"),
            IM_END => bytes.extend_from_slice(b"<|im_end|>"),
            IMAGE_PAD => {}
            b => bytes.push(b as u8),
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

/// What a reply's message generated, as text: its reasoning in `<think>` (when in a field of its own), its content,
/// and each tool call as Hermes writes it.
fn generated_text(message: &Value) -> String {
    let mut text = String::new();
    if let Some(r) = message["reasoning"].as_str().or(message["reasoning_content"].as_str()) {
        text.push_str(&format!("<think>{r}</think>\n"));
    }
    text.push_str(message["content"].as_str().unwrap_or_default());
    for call in message["tool_calls"].as_array().into_iter().flatten() {
        let f = &call["function"];
        let args: Value = f["arguments"].as_str().and_then(|a| serde_json::from_str(a).ok()).unwrap_or(Value::Null);
        text.push_str(&format!("<tool_call>\n{}\n</tool_call>", json!({"name": f["name"], "arguments": args})));
    }
    text
}

/// A logprob in (-5, 0) for `id` at `place`.
fn logprob(id: u32, place: usize) -> f64 {
    let digest = Sha256::digest(format!("{id}:{place}").as_bytes());
    -(f64::from(u16::from_le_bytes([digest[0], digest[1]])) + 1.0) / 65_537.0 * 5.0
}

/// `reply` (a 200 chat completion) with the token fields `asked` names, for `request`.
pub fn with_tokens(mut reply: Value, request: &Value, asked: Asked, options: FakeTokens) -> Value {
    let message = reply["choices"][0]["message"].clone();
    let mut completion = tokenize(&generated_text(&message), false);
    completion.push(IM_END);
    let logprobs: Vec<Value> = completion
        .iter()
        .enumerate()
        .map(|(i, id)| {
            // llama-server sends an end-of-turn token's text as nothing (it does not accept special pieces).
            let token = if asked == Asked::Llamacpp && *id == IM_END { String::new() } else { detokenize(&[*id]) };
            let lp = logprob(*id, i);
            match asked {
                Asked::Llamacpp => json!({"id": id, "token": token, "bytes": token.as_bytes(), "logprob": lp,
                    "top_logprobs": [{"id": id, "token": token, "bytes": token.as_bytes(), "logprob": lp}]}),
                Asked::Vllm | Asked::Sglang => {
                    json!({"token": token, "bytes": token.as_bytes(), "logprob": lp, "top_logprobs": []})
                }
            }
        })
        .collect();
    // Each image as the run of placeholder ids vLLM and SGLang expand it to; llama-server counts its image tokens the
    // same, so one prompt serves every dialect's count.
    let pad: String = "\u{0}".repeat(IMAGE_TOKENS); // stands for the run of placeholder ids, replaced below
    let text = template(request, options, &pad);
    let prompt: Vec<u32> = tokenize(&text, true).into_iter().map(|id| if id == 0 { IMAGE_PAD } else { id }).collect();
    let prompt_len = prompt.len();
    reply["usage"] = json!({"prompt_tokens": prompt_len, "completion_tokens": completion.len(),
        "total_tokens": prompt_len + completion.len()});
    let choice = &mut reply["choices"][0];
    choice["logprobs"] = json!({"content": logprobs});
    match asked {
        Asked::Vllm => {
            choice["token_ids"] = json!(completion);
            reply["prompt_token_ids"] = json!(prompt);
        }
        Asked::Sglang => {
            choice["prompt_token_ids"] = json!(prompt);
            choice["response_token_ids"] = json!(completion);
        }
        Asked::Llamacpp => {}
    }
    reply
}

/// llama-server's `POST /apply-template`: `{"prompt": TEXT}`.
pub fn apply_template(request: &Value, options: FakeTokens) -> Value {
    json!({"prompt": template(request, options, MEDIA_MARKER)})
}

/// llama-server's `POST /tokenize` (`content`, `parse_special` default true; `add_special` adds nothing here).
pub fn tokenize_endpoint(request: &Value) -> Value {
    let content = request["content"].as_str().unwrap_or_default();
    json!({"tokens": tokenize(content, request["parse_special"].as_bool().unwrap_or(true))})
}

/// llama-server's `POST /detokenize`.
pub fn detokenize_endpoint(request: &Value) -> Value {
    let ids: Vec<u32> = serde_json::from_value(request["tokens"].clone()).unwrap_or_default();
    json!({"content": detokenize(&ids)})
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turn_renders_and_tokenises_as_chatml_with_each_dialects_fields() {
        let request = json!({"messages": [{"role": "system", "content": "s"}, {"role": "user", "content": [
            {"type": "image_url", "image_url": {"url": "data:image/jpeg;base64,AA"}}, {"type": "text", "text": "go"}]}]});
        let reply = json!({"choices": [{"message": {"role": "assistant", "content": "ok"}}]});
        let v = with_tokens(reply.clone(), &request, Asked::Vllm, FakeTokens::default());
        let prompt: Vec<u32> = serde_json::from_value(v["prompt_token_ids"].clone()).unwrap();
        assert_eq!(prompt.iter().filter(|id| **id == IMAGE_PAD).count(), IMAGE_TOKENS);
        assert_eq!(v["choices"][0]["token_ids"], json!([111, 107, IM_END]));
        assert_eq!(v["usage"]["prompt_tokens"], json!(prompt.len()));
        let l = with_tokens(reply, &request, Asked::Llamacpp, FakeTokens::default());
        assert_eq!(l["choices"][0]["logprobs"]["content"][2]["id"], json!(IM_END));
        assert_eq!(l["usage"]["prompt_tokens"], v["usage"]["prompt_tokens"], "the same prompt, counted alike");
        let templated = apply_template(&request, FakeTokens::default())["prompt"].as_str().unwrap().to_string();
        assert_eq!(
            templated,
            "<|im_start|>system\ns<|im_end|>\n<|im_start|>user\n<__media__>go<|im_end|>\n<|im_start|>assistant\n"
        );
        assert_eq!(detokenize(&tokenize(&templated, true)), templated);
    }

    #[test]
    fn rewriting_history_drops_earlier_reasoning_only() {
        let request = json!({"messages": [{"role": "user", "content": "a"},
            {"role": "assistant", "content": "<think>t</think> x"}, {"role": "user", "content": "b"}]});
        let kept = template(&request, FakeTokens::default(), "");
        let rewritten = template(&request, FakeTokens { rewrite_history: true, ..FakeTokens::default() }, "");
        assert!(kept.contains("<think>t</think> x") && rewritten.contains("assistant\nx<|im_end|>"), "{rewritten}");
    }
}

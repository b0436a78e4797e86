//! Token capture (`--record-tokens`): what each server dialect is asked for, and how its reply's token fields are
//! read. Each dialect's fields are pinned from its own source:
//! - vLLM (`vllm/entrypoints/openai/protocol.py`, 0.10.2 and later): the request's `return_token_ids` and
//!   `logprobs`; the reply's top-level `prompt_token_ids`, `choices[].token_ids` and
//!   `choices[].logprobs.content[].logprob`.
//! - SGLang (`python/sglang/srt/entrypoints/openai/protocol.py`): the request's `return_prompt_token_ids`,
//!   `return_token_ids` and `logprobs`; the reply's `choices[].prompt_token_ids`, `choices[].response_token_ids` and
//!   the same logprobs.
//! - llama.cpp's llama-server (`tools/server`): `logprobs` with `top_logprobs` 1 (it gives none for 0); each
//!   `choices[].logprobs.content[]` entry carries its token's `id`. It returns no prompt ids, so the prompt is its
//!   own `POST /apply-template` of the same body, then `POST /tokenize` with `add_special` and `parse_special`, as
//!   its chat completions tokenise it.
//! - Ollama and hosted APIs return no token ids: `--record-tokens` is refused for them before the run.

use serde::Deserialize;

use super::ServerProfile;

/// What a reply said of its tokens, before the actor adds the turn's messages and images.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReplyTokens {
    /// Where they came from.
    pub source: &'static str,
    /// The prompt's ids (llama-server: its text tokens, images left out).
    pub prompt_ids: Vec<u32>,
    /// The sampled ids.
    pub completion_ids: Vec<u32>,
    /// One log-probability per sampled id, or none.
    pub completion_logprobs: Vec<f64>,
    /// The completion as its tokens spell it, when the server says (llama-server's logprob entries carry each
    /// token's bytes; its end-of-turn token has none).
    pub completion_text: Option<String>,
    /// llama-server with images: where each image's embeddings go into `prompt_ids`, and how many tokens it took
    /// when that can be told (empty otherwise: images in ids are found by the actor).
    pub image_places: Vec<(u32, Option<u32>)>,
    /// What the server left out.
    pub gaps: Vec<String>,
}

impl ServerProfile {
    /// Whether servers of this dialect can return token ids; `Err` says why not and what to do.
    pub fn token_capture(self) -> Result<(), &'static str> {
        match self {
            Self::Vllm | Self::Sglang | Self::Llamacpp => Ok(()),
            Self::Ollama => Err("Ollama's OpenAI-compatible API returns no token ids (nor logprobs)"),
            Self::Openai => {
                Err("hosted OpenAI-compatible APIs return no token ids (their logprobs name tokens as text)")
            }
        }
    }

    /// The name of where this dialect's token ids come from.
    fn token_source(self) -> &'static str {
        match self {
            Self::Vllm => "vllm return_token_ids",
            Self::Sglang => "sglang return_token_ids",
            Self::Llamacpp => "llamacpp logprobs, /apply-template, /tokenize",
            Self::Ollama | Self::Openai => "none",
        }
    }
}

/// The fix named when recording tokens is refused.
pub const TOKENS_FIX: &str = "serve the model with vLLM (0.10.2 or later), SGLang or llama.cpp's llama-server, and \
                              set the matching profile; or run without recording tokens (record_tokens)";

/// The token fields of a chat completion, as each dialect writes them (unknown ones ignored).
#[derive(Debug, Default, Deserialize)]
pub(super) struct CompletionTokens {
    /// vLLM: the prompt's ids, at the top level.
    #[serde(default)]
    pub prompt_token_ids: Option<Vec<u32>>,
}

/// A choice's token fields.
#[derive(Debug, Default, Deserialize)]
pub(super) struct ChoiceTokens {
    /// vLLM: the sampled ids.
    #[serde(default)]
    pub token_ids: Option<Vec<u32>>,
    /// SGLang: the prompt's ids.
    #[serde(default)]
    pub prompt_token_ids: Option<Vec<u32>>,
    /// SGLang: the sampled ids.
    #[serde(default)]
    pub response_token_ids: Option<Vec<u32>>,
    /// Every dialect: the sampled tokens' logprobs.
    #[serde(default)]
    pub logprobs: Option<ChoiceLogprobs>,
}

#[derive(Debug, Default, Deserialize)]
pub(super) struct ChoiceLogprobs {
    #[serde(default)]
    content: Option<Vec<TokenLogprob>>,
}

#[derive(Debug, Deserialize)]
struct TokenLogprob {
    /// llama-server: the token's id.
    #[serde(default)]
    id: Option<u32>,
    logprob: f64,
    /// The token's bytes (every dialect sends them; llama-server's carry a character split across tokens whole).
    #[serde(default)]
    bytes: Option<Vec<u8>>,
}

/// Why a reply's tokens cannot be recorded: the server did not send what `--record-tokens` needs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MissingTokens(pub String);

/// The tokens of one reply in `profile`'s dialect. `completion_tokens` is the server's usage count, which the
/// ids are checked against. llama-server's prompt ids are not in its reply: they are `prompt_ids`, fetched apart.
pub(super) fn read_reply_tokens(
    profile: ServerProfile,
    top: CompletionTokens,
    choice: ChoiceTokens,
    completion_tokens: u64,
    prompt_ids: Option<Vec<u32>>,
) -> Result<ReplyTokens, MissingTokens> {
    let entries = choice.logprobs.and_then(|l| l.content).unwrap_or_default();
    let (prompt, completion) = match profile {
        ServerProfile::Vllm => (top.prompt_token_ids, choice.token_ids),
        ServerProfile::Sglang => (choice.prompt_token_ids, choice.response_token_ids),
        ServerProfile::Llamacpp => {
            let ids: Option<Vec<u32>> = entries.iter().map(|e| e.id).collect();
            (prompt_ids, ids.filter(|_| !entries.is_empty() || completion_tokens == 0))
        }
        ServerProfile::Ollama | ServerProfile::Openai => (None, None),
    };
    let what = |field: &str| {
        MissingTokens(format!(
            "the {} server's reply has no {field}, which recording tokens needs{}",
            profile.as_str(),
            match profile {
                ServerProfile::Vllm => " (vLLM returns them from 0.10.2 on, for return_token_ids)",
                ServerProfile::Sglang => " (SGLang returns them for return_prompt_token_ids and return_token_ids)",
                _ => "",
            }
        ))
    };
    let prompt_ids = prompt.ok_or_else(|| what("prompt token ids"))?;
    let completion_ids = completion.ok_or_else(|| what("completion token ids"))?;
    let mut gaps = Vec::new();
    let mut completion_logprobs: Vec<f64> = entries.iter().map(|e| e.logprob).collect();
    if completion_logprobs.len() != completion_ids.len() {
        gaps.push(format!(
            "the server gave {} logprobs for {} completion tokens; none are kept",
            completion_logprobs.len(),
            completion_ids.len()
        ));
        completion_logprobs.clear();
    }
    if completion_ids.len() as u64 != completion_tokens && completion_tokens > 0 {
        // llama-server folds a token that ends inside a UTF-8 character into the next token's logprob entry.
        gaps.push(format!(
            "the server counted {completion_tokens} completion tokens and gave {} ids",
            completion_ids.len()
        ));
    }
    // Only llama-server's bytes are known to leave out its end-of-turn token (vLLM and SGLang may spell it).
    let completion_text = (profile == ServerProfile::Llamacpp && gaps.is_empty())
        .then(|| entries.iter().map(|e| e.bytes.clone()).collect::<Option<Vec<Vec<u8>>>>())
        .flatten()
        .and_then(|parts| String::from_utf8(parts.concat()).ok());
    Ok(ReplyTokens {
        source: profile.token_source(),
        prompt_ids,
        completion_ids,
        completion_logprobs,
        completion_text,
        image_places: Vec::new(),
        gaps,
    })
}

/// llama-server's marker for a media item in a templated prompt (mtmd's default marker): the text between markers
/// is tokenised piece by piece, and each image's embeddings go in between.
pub const LLAMACPP_MEDIA_MARKER: &str = "<__media__>";

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::{Value, json};

    fn read(profile: ServerProfile, reply: Value, prompt: Option<Vec<u32>>) -> Result<ReplyTokens, MissingTokens> {
        let top: CompletionTokens = serde_json::from_value(reply.clone()).unwrap();
        let choice: ChoiceTokens = serde_json::from_value(reply["choices"][0].clone()).unwrap();
        let n = reply["usage"]["completion_tokens"].as_u64().unwrap_or(0);
        read_reply_tokens(profile, top, choice, n, prompt)
    }

    /// Each dialect's reply as its source writes it, trimmed to the fields that matter.
    #[test]
    fn each_dialects_token_fields_are_read_where_its_server_writes_them() {
        let logprobs = json!({"content": [
            {"token": "a", "logprob": -0.5, "bytes": [97], "top_logprobs": []},
            {"token": "b", "logprob": -1.5, "bytes": [98], "top_logprobs": []}
        ]});
        let vllm = json!({"prompt_token_ids": [1, 2, 3], "usage": {"completion_tokens": 2},
            "choices": [{"message": {"content": "ab"}, "token_ids": [7, 8], "logprobs": logprobs}]});
        let sglang = json!({"usage": {"completion_tokens": 2}, "choices": [{"message": {"content": "ab"},
            "prompt_token_ids": [1, 2, 3], "response_token_ids": [7, 8], "logprobs": logprobs}]});
        let llama = json!({"usage": {"completion_tokens": 2}, "choices": [{"message": {"content": "ab"},
        "logprobs": {"content": [
            {"id": 7, "token": "a", "bytes": [97], "logprob": -0.5, "top_logprobs": [{"id": 7, "token": "a", "bytes": [97], "logprob": -0.5}]},
            {"id": 8, "token": "b", "bytes": [98], "logprob": -1.5, "top_logprobs": []}
        ]}}]});
        for (profile, reply, prompt) in [
            (ServerProfile::Vllm, vllm, None),
            (ServerProfile::Sglang, sglang, None),
            (ServerProfile::Llamacpp, llama, Some(vec![1, 2, 3])),
        ] {
            let t = read(profile, reply, prompt).unwrap();
            assert_eq!((t.prompt_ids, t.completion_ids), (vec![1, 2, 3], vec![7, 8]), "{profile:?}");
            assert_eq!(t.completion_logprobs, vec![-0.5, -1.5], "{profile:?}");
            assert!(t.gaps.is_empty(), "{profile:?}: {:?}", t.gaps);
        }
    }

    #[test]
    fn a_server_that_ignores_the_token_fields_is_named_with_what_it_left_out() {
        // vLLM before 0.10.2 ignores return_token_ids: the reply is an ordinary completion.
        let old = json!({"usage": {"completion_tokens": 1}, "choices": [{"message": {"content": "a"}}]});
        let e = read(ServerProfile::Vllm, old, None).unwrap_err();
        assert!(e.0.contains("no prompt token ids") && e.0.contains("0.10.2"), "{}", e.0);
        for profile in [ServerProfile::Ollama, ServerProfile::Openai] {
            assert!(profile.token_capture().is_err());
        }
    }

    #[test]
    fn logprobs_that_do_not_match_the_ids_are_dropped_and_said() {
        // llama-server merges a token that ends inside a UTF-8 character into the next entry: 3 tokens, 2 entries.
        let reply = json!({"usage": {"completion_tokens": 3}, "choices": [{"message": {"content": "é"},
            "logprobs": {"content": [{"id": 5, "logprob": -1.0}, {"id": 6, "logprob": -2.0}]}}]});
        let t = read(ServerProfile::Llamacpp, reply, Some(vec![1])).unwrap();
        assert_eq!(t.completion_ids, vec![5, 6]);
        assert!(t.gaps[0].contains("counted 3 completion tokens and gave 2 ids"), "{:?}", t.gaps);
        let vllm = json!({"prompt_token_ids": [1], "usage": {"completion_tokens": 2},
            "choices": [{"message": {"content": "ab"}, "token_ids": [7, 8], "logprobs": {"content": [{"logprob": -1.0}]}}]});
        let t = read(ServerProfile::Vllm, vllm, None).unwrap();
        assert!(t.completion_logprobs.is_empty() && t.gaps[0].contains("1 logprobs for 2"), "{:?}", t.gaps);
    }
}

//! The model client seam: a chat-completions request in, an assistant message out.
//!
//! [`ModelClient`] is the one boundary between praxis and a model. The real implementation is
//! [`OpenAiClient`] (any OpenAI-compatible server: vLLM, SGLang, llama.cpp, Ollama, hosted APIs); tests drive it
//! against the fake server of the praxis-fake-server crate.
//!
//! Failure rules: a transient failure (connect error, timeout, 429, 5xx) is retried with bounded exponential
//! backoff and jitter, honouring `Retry-After`; when the retries run out the episode ends as `errored` and the
//! run goes on. A failure that will not change on retry (bad request, unknown model, image input not supported,
//! bad key) is [`ModelError::Fatal`]: the runner stops the whole run at once with the server's message and a fix,
//! as it does for [`ModelError::NoTokens`] (`--record-tokens` asked of a server whose reply carries none).
//! Before any episode starts, [`ModelClient::check`] asks the server for its model list with the same retries, so
//! a server that is down or a wrong URL stops the run at once ([`ModelError::Unreachable`]) instead of turning
//! every episode into an errored one.

mod config;
#[cfg(feature = "http")]
mod http;
mod profile;
// Reading a reply's token fields is the HTTP client's; without it (the fuzz target's build) only the types are used.
#[cfg_attr(not(feature = "http"), allow(dead_code))]
mod tokens;

use std::future::Future;

use serde::{Deserialize, Serialize};

pub use config::{ClientConfig, ImageProbe};
#[cfg(feature = "http")]
pub use http::OpenAiClient;
pub use profile::{ServerProfile, call_schema, tool_schema};
pub use tokens::{LLAMACPP_MEDIA_MARKER, ReplyTokens, TOKENS_FIX};

use crate::message::AssistantMessage;

/// Decoding settings sent with every request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sampling {
    /// Sampling temperature.
    pub temperature: f64,
    /// Nucleus sampling (`null`: not sent).
    pub top_p: Option<f64>,
    /// Top-k (not sent to servers that ignore it). Written as `null` when off, since a missing key takes the
    /// default.
    pub top_k: Option<u32>,
    /// Completion token cap.
    pub max_tokens: u32,
    /// Stop sequences.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub stop: Vec<String>,
    /// `chat_template_kwargs.enable_thinking` (not sent to Ollama; `null`: not sent at all).
    pub enable_thinking: Option<bool>,
}

impl Default for Sampling {
    /// The Capek 0.5 report's decoding: temperature 0.7, top-p 0.95, top-k 20, 16,384 tokens, thinking on.
    fn default() -> Self {
        Self {
            temperature: 0.7,
            top_p: Some(0.95),
            top_k: Some(20),
            max_tokens: 16_384,
            stop: Vec::new(),
            enable_thinking: Some(true),
        }
    }
}

/// One part of a user message.
#[derive(Debug, Clone, PartialEq)]
pub enum Part {
    /// Text (a message of text alone is sent as one string).
    Text(String),
    /// Text sent as a typed part whatever else the message holds, as clients that always send a list of parts
    /// (EmbodiedBench's) send it.
    TypedText(String),
    /// An image as a data URL (`data:image/jpeg;base64,…`), shared: a frame's URL is ~80 KB and goes into the
    /// request of its own turn and of the next `history_frames` turns without being copied.
    ImageUrl(std::sync::Arc<String>),
}

/// A chat message.
#[derive(Debug, Clone, PartialEq)]
pub struct ChatMessage {
    /// `system`, `user` or `assistant`.
    pub role: &'static str,
    /// Its parts.
    pub parts: Vec<Part>,
}

/// A request, independent of the server's dialect.
#[derive(Debug, Clone, PartialEq)]
pub struct ChatRequest {
    /// The conversation.
    pub messages: Vec<ChatMessage>,
    /// Offer the navigate / interact_pixel / report tool schema.
    pub tools: bool,
    /// Send the schema of one call as `response_format`, so the server decodes the reply under its grammar.
    pub response_schema: bool,
    /// A `response_format` to send instead (the skill interface's plan schema, see
    /// [`crate::skill_prompt::plan_format`]).
    pub plan_format: Option<std::sync::Arc<serde_json::Value>>,
    /// Decoding settings.
    pub sampling: Sampling,
    /// Request seed (derived from the episode seed and step, so a seeded server reproduces its replies).
    pub seed: u64,
    /// The episode and step, sent as `x-praxis-episode` / `x-praxis-step` headers (servers ignore them; the fake
    /// server keys its state on them).
    pub episode_id: String,
    /// Step index, 1-based.
    pub step: u32,
    /// Ask for the turn's token ids and logprobs (`--record-tokens`), in the dialect's own fields.
    pub record_tokens: bool,
}

/// Token usage reported by the server.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Usage {
    /// Prompt tokens.
    pub prompt_tokens: u64,
    /// Completion tokens.
    pub completion_tokens: u64,
}

/// A successful reply.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelReply {
    /// The assistant message.
    pub message: AssistantMessage,
    /// `stop`, `tool_calls`, `length`, ...
    pub finish_reason: Option<String>,
    /// Token usage.
    pub usage: Usage,
    /// Wall time of the successful attempt, milliseconds.
    pub latency_ms: u64,
    /// Attempts made (1 when the first succeeded).
    pub attempts: u32,
    /// The server's own speeds for the call, when it reports them (llama-server's `timings`).
    pub speeds: Option<ServerSpeeds>,
    /// The turn's tokens, when the request asked for them.
    pub tokens: Option<ReplyTokens>,
}

/// Speeds a server reports for one call (llama.cpp's `timings`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ServerSpeeds {
    /// Prompt processing, tokens per second.
    pub prompt_tokens_per_s: Option<f64>,
    /// Generation, tokens per second.
    pub completion_tokens_per_s: Option<f64>,
}

/// Why a request failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ModelError {
    /// The server refused in a way that will not change on retry: stop the run.
    #[error("the model server refused the request (HTTP {status}): {message}\nfix: {fix}")]
    Fatal {
        /// HTTP status.
        status: u16,
        /// The server's message.
        message: String,
        /// What to change.
        fix: String,
    },
    /// Transient failures outlasted the retries.
    #[error("the model server failed {attempts} times; last: {last}")]
    Exhausted {
        /// Attempts made.
        attempts: u32,
        /// The last failure.
        last: String,
    },
    /// The server did not answer the check made before the run, within the retries.
    #[error(
        "cannot reach the model server at {url} ({attempts} attempts; last: {last})\nfix: start the server, or \
         check model_url: it is the base URL, ending in /v1 (e.g. http://localhost:8000/v1)"
    )]
    Unreachable {
        /// The URL asked.
        url: String,
        /// Attempts made.
        attempts: u32,
        /// The last failure.
        last: String,
    },
    /// The server says of itself that it cannot serve this run (found before any episode starts).
    #[error("the model server cannot serve this run: {message}\nfix: {fix}")]
    Unsuitable {
        /// What the server said.
        message: String,
        /// What to change.
        fix: String,
    },
    /// The reply body passed the size limit; it was abandoned unread (not retried: it would come again).
    #[error("the model server's reply passed {limit_bytes} bytes and was abandoned")]
    ReplyTooLarge {
        /// The limit, bytes.
        limit_bytes: u64,
    },
    /// The server generated a reply and could not parse it into the requested format, so it sent none (llama-server's
    /// HTTP 500 "does not match the expected ... format"). Not retried: the same seed generates the same reply. The
    /// model actor counts it as an unusable reply, as it would the text had the server sent it.
    #[error("the model server could not parse the model's reply: {0}")]
    UnreadReply(String),
    /// The reply was not a chat completion.
    #[error("the model server's reply is not a chat completion: {0}")]
    BadReply(String),
    /// `--record-tokens` was asked and the server's reply does not carry them: every reply would lack them, so the
    /// run stops.
    #[error("{0}\nfix: {TOKENS_FIX}")]
    NoTokens(String),
    /// The HTTP client could not start (its TLS stack, on this machine): no request was sent.
    #[error("cannot start the HTTP client: {message}")]
    ClientStart {
        /// What the HTTP library said.
        message: String,
    },
    /// The request could not be written as JSON (a bug in praxis, not in the server or the pack).
    #[error("cannot serialise the chat request: {0}")]
    Request(String),
}

/// A chat-completions model.
///
/// Implementations are shared across every episode in flight (`Send + Sync`) and must be safe to call
/// concurrently; each call is independent (no conversation state is kept between calls).
pub trait ModelClient: Send + Sync + 'static {
    /// Sends one request, with retries for transient failures.
    fn complete(&self, request: &ChatRequest) -> impl Future<Output = Result<ModelReply, ModelError>> + Send;

    /// Checks, once before a run, that the server answers; the runner calls it before any episode starts.
    ///
    /// `Err` only for what would fail every request ([`ModelError::Unreachable`], [`ModelError::Fatal`] for a
    /// refused key, [`ModelError::Unsuitable`] for images sent to a server without vision); anything doubtful (no model list, the model not listed) is logged and the run goes on, since
    /// the first request then tells for sure. Clients with nothing to check keep this default.
    fn check(&self) -> impl Future<Output = Result<(), ModelError>> + Send {
        std::future::ready(Ok(()))
    }
}

//! How the client reaches a server: [`ClientConfig`], with every client setting's default.

use super::ServerProfile;

/// How to reach the server.
#[derive(Debug, Clone, PartialEq)]
pub struct ClientConfig {
    /// Base URL including `/v1`, as OpenAI clients take it.
    pub base_url: String,
    /// The served model name.
    pub model: String,
    /// The dialect.
    pub profile: ServerProfile,
    /// The API key (read from the environment; never logged or written).
    pub api_key: Option<String>,
    /// Per-request timeout, seconds.
    pub timeout_secs: f64,
    /// Retries after the first attempt for transient failures.
    pub max_retries: u32,
    /// First backoff delay, milliseconds.
    pub backoff_min_ms: u64,
    /// Largest backoff delay, milliseconds.
    pub backoff_max_ms: u64,
    /// The largest reply body read, bytes: a longer one is abandoned as it streams in, never buffered whole.
    pub max_reply_bytes: u64,
    /// The prompts carry images: a server that says it cannot take them is refused before any episode.
    pub needs_images: bool,
    /// The context one request needs (the longest prompt's estimate plus `max_tokens`): [`ModelClient::check`]
    /// warns when a server's per-slot context is smaller.
    pub needs_context_tokens: Option<u64>,
    /// A frame as the run sends it (a data URL) and the most a request carries, for llama-server's check to count
    /// the image tokens the server itself gives a frame and add them to `needs_context_tokens`.
    pub image_probe: Option<ImageProbe>,
}

/// A frame as a run sends it, and how many one request carries at most.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageProbe {
    /// The frame's data URL (the run's size and encoding: a server's image token count depends on both).
    pub data_url: String,
    /// Frames in the longest request.
    pub per_request: u32,
}

impl ClientConfig {
    /// Defaults for a server at `base_url`.
    pub fn new(base_url: &str, model: &str, profile: ServerProfile) -> Self {
        Self {
            base_url: base_url.trim_end_matches('/').to_string(),
            model: model.to_string(),
            profile,
            api_key: None,
            timeout_secs: 600.0,
            max_retries: 6,
            backoff_min_ms: 500,
            backoff_max_ms: 30_000,
            // 16,384 tokens of text are ~64 KiB, ~400 KiB if every character were JSON-escaped; 4 MiB also holds
            // the reasoning beside it, and keeps 256 replies in flight under a gigabyte.
            max_reply_bytes: 4 << 20,
            needs_images: false,
            needs_context_tokens: None,
            image_probe: None,
        }
    }
}

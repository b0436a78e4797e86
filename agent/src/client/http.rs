//! `OpenAiClient`: the real HTTP client for OpenAI-compatible servers.

use std::time::{Duration, Instant};

use backon::{BackoffBuilder, ExponentialBuilder};
use serde::Deserialize;

use super::tokens::{ChoiceTokens, CompletionTokens, read_reply_tokens};
use super::{
    ChatRequest, ClientConfig, LLAMACPP_MEDIA_MARKER, ModelClient, ModelError, ModelReply, ServerProfile, ServerSpeeds,
    Usage,
};
use crate::message::AssistantMessage;

/// An OpenAI-compatible chat-completions client over HTTP (reqwest with rustls).
pub struct OpenAiClient {
    http: reqwest::Client,
    config: ClientConfig,
    /// Whether "did not answer" was said: once is enough while the runner waits for the server.
    warned_unanswered: std::sync::atomic::AtomicBool,
}

impl std::fmt::Debug for OpenAiClient {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The key is never printed.
        f.debug_struct("OpenAiClient")
            .field("base_url", &self.config.base_url)
            .field("model", &self.config.model)
            .finish()
    }
}

#[derive(Deserialize)]
struct Completion {
    choices: Vec<Choice>,
    #[serde(default)]
    usage: Option<UsageBody>,
    /// llama.cpp's llama-server adds its own speeds (not part of the OpenAI API; other servers send none).
    #[serde(default)]
    timings: Option<TimingsBody>,
    /// Token ids where the dialect puts them at the top level.
    #[serde(flatten)]
    tokens: CompletionTokens,
}

#[derive(Deserialize)]
struct TimingsBody {
    #[serde(default)]
    prompt_per_second: Option<f64>,
    #[serde(default)]
    predicted_per_second: Option<f64>,
}

#[derive(Deserialize)]
struct Choice {
    message: AssistantMessage,
    #[serde(default)]
    finish_reason: Option<String>,
    /// Token ids and logprobs where the dialect puts them in the choice.
    #[serde(flatten)]
    tokens: ChoiceTokens,
}

#[derive(Deserialize)]
struct UsageBody {
    #[serde(default)]
    prompt_tokens: u64,
    #[serde(default)]
    completion_tokens: u64,
}

/// One attempt's outcome.
enum Attempt<T> {
    Done(T),
    Retry { why: String, after: Option<Duration> },
    Stop(ModelError),
}

/// Why [`OpenAiClient::with_retries`] gave up.
enum GaveUp {
    Stopped(ModelError),
    Exhausted { attempts: u32, last: String },
}

impl OpenAiClient {
    /// A client; fails only when the TLS stack cannot start.
    pub fn new(config: ClientConfig) -> Result<Self, ModelError> {
        let http = reqwest::Client::builder()
            .timeout(Duration::from_secs_f64(config.timeout_secs.max(0.001)))
            .pool_max_idle_per_host(1024)
            .build()
            .map_err(|e| ModelError::ClientStart { message: e.to_string() })?;
        Ok(Self { http, config, warned_unanswered: std::sync::atomic::AtomicBool::new(false) })
    }

    async fn attempt(&self, body: &bytes::Bytes, request: &ChatRequest, attempts: u32) -> Attempt<ModelReply> {
        let url = format!("{}/chat/completions", self.config.base_url);
        let mut req = self
            .http
            .post(&url)
            .header("x-praxis-episode", &request.episode_id)
            .header("x-praxis-step", request.step.to_string())
            .header("x-praxis-attempt", attempts.to_string())
            .header(reqwest::header::CONTENT_TYPE, "application/json")
            .body(body.clone());
        if let Some(key) = &self.config.api_key {
            req = req.bearer_auth(key);
        }
        let started = Instant::now();
        let response = match req.send().await {
            Ok(r) => r,
            Err(e) => return Attempt::Retry { why: format!("{url}: {}", without_url(e)), after: None },
        };
        let status = response.status();
        let retry_after = response
            .headers()
            .get(reqwest::header::RETRY_AFTER)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<f64>().ok())
            .map(|s| Duration::from_secs_f64(s.clamp(0.0, 300.0)));
        let text = match read_capped(response, self.config.max_reply_bytes).await {
            Ok(t) => t,
            Err(Unread::Transport(why)) => return Attempt::Retry { why, after: None },
            Err(Unread::Stop(e)) => return Attempt::Stop(e),
        };
        if status.as_u16() == 429 || status.is_server_error() {
            if status.as_u16() == 500 && text.contains("image input is not supported") {
                return Attempt::Stop(fatal(status.as_u16(), &text, &self.config));
            }
            if status.as_u16() == 500 && text.contains("does not match the expected") {
                return Attempt::Stop(ModelError::UnreadReply(server_message(&text)));
            }
            return Attempt::Retry { why: format!("HTTP {status}: {}", snippet(&text)), after: retry_after };
        }
        if !status.is_success() {
            return Attempt::Stop(fatal(status.as_u16(), &text, &self.config));
        }
        let completion: Completion = match serde_json::from_str(&text) {
            Ok(c) => c,
            Err(e) => return Attempt::Stop(ModelError::BadReply(format!("{e}: {}", snippet(&text)))),
        };
        let Some(choice) = completion.choices.into_iter().next() else {
            return Attempt::Stop(ModelError::BadReply("no choices in the reply".into()));
        };
        let usage = completion.usage.map_or(Usage::default(), |u| Usage {
            prompt_tokens: u.prompt_tokens,
            completion_tokens: u.completion_tokens,
        });
        let speeds = completion.timings.map(|t| ServerSpeeds {
            prompt_tokens_per_s: t.prompt_per_second.filter(|v| v.is_finite()),
            completion_tokens_per_s: t.predicted_per_second.filter(|v| v.is_finite()),
        });
        let latency_ms = started.elapsed().as_millis() as u64;
        let tokens = if request.record_tokens {
            let prompt = if self.config.profile == ServerProfile::Llamacpp {
                match self.llamacpp_prompt(body, usage.prompt_tokens).await {
                    Ok(p) => Some(p),
                    Err(stop) => return stop,
                }
            } else {
                None
            };
            let (prompt_ids, places, mut gaps) = match prompt {
                Some((ids, places, gaps)) => (Some(ids), places, gaps),
                None => (None, Vec::new(), Vec::new()),
            };
            match read_reply_tokens(
                self.config.profile,
                completion.tokens,
                choice.tokens,
                usage.completion_tokens,
                prompt_ids,
            ) {
                Ok(mut t) => {
                    t.image_places = places;
                    t.gaps.append(&mut gaps);
                    Some(t)
                }
                Err(missing) => return Attempt::Stop(ModelError::NoTokens(missing.0)),
            }
        } else {
            None
        };
        let mut message = choice.message;
        message.generated = tokens.as_ref().and_then(|t| t.completion_text.clone());
        Attempt::Done(ModelReply {
            speeds,
            message,
            finish_reason: choice.finish_reason,
            usage,
            latency_ms,
            attempts,
            tokens,
        })
    }

    /// llama-server's prompt ids for a request body: its own `/apply-template` of the body, then `/tokenize` of the
    /// text as its chat completions tokenise it (`add_special` and `parse_special` on). With images the template
    /// holds one media marker per image; the text between markers is tokenised piece by piece, as llama-server's
    /// multimodal path does, and each image's place (and its token count, when the prompt's count tells it) is
    /// returned beside the ids. An `Err` is the attempt's outcome.
    async fn llamacpp_prompt(
        &self,
        body: &bytes::Bytes,
        prompt_tokens: u64,
    ) -> Result<(Vec<u32>, Vec<(u32, Option<u32>)>, Vec<String>), Attempt<ModelReply>> {
        #[derive(Deserialize)]
        struct Templated {
            prompt: String,
        }
        #[derive(Deserialize)]
        struct Tokenized {
            tokens: Vec<u32>,
        }
        let root = self.config.base_url.strip_suffix("/v1").unwrap_or(&self.config.base_url);
        let templated: Templated = self.post_json(&format!("{root}/apply-template"), body.clone()).await?;
        let pieces: Vec<&str> = templated.prompt.split(LLAMACPP_MEDIA_MARKER).collect();
        let (mut ids, mut places) = (Vec::new(), Vec::new());
        for (i, piece) in pieces.iter().enumerate() {
            if i > 0 {
                places.push((ids.len() as u32, None));
            }
            if piece.is_empty() {
                continue;
            }
            let ask = serde_json::json!({"content": piece, "add_special": i == 0, "parse_special": true});
            let tokenized: Tokenized =
                self.post_json(&format!("{root}/tokenize"), bytes::Bytes::from(ask.to_string())).await?;
            ids.extend(tokenized.tokens);
        }
        let mut gaps = Vec::new();
        if !places.is_empty() {
            // Frames of one run are one size, so each image takes the same share of what the text did not.
            let images = places.len() as u64;
            let rest = prompt_tokens.saturating_sub(ids.len() as u64);
            if rest > 0 && rest.is_multiple_of(images) {
                places.iter_mut().for_each(|p| p.1 = Some((rest / images) as u32));
            } else {
                gaps.push(format!(
                    "the server counted {prompt_tokens} prompt tokens, {} of them text: the {images} images' token                      counts cannot be told apart",
                    ids.len()
                ));
            }
        }
        Ok((ids, places, gaps))
    }

    /// One POST of a JSON body to one of the server's own endpoints, read as `T`; a failure is the attempt's
    /// outcome (transport trouble retried, anything else stops).
    async fn post_json<T: serde::de::DeserializeOwned>(
        &self,
        url: &str,
        body: bytes::Bytes,
    ) -> Result<T, Attempt<ModelReply>> {
        let mut req = self.http.post(url).header(reqwest::header::CONTENT_TYPE, "application/json").body(body);
        if let Some(key) = &self.config.api_key {
            req = req.bearer_auth(key);
        }
        let response =
            req.send().await.map_err(|e| Attempt::Retry { why: format!("{url}: {}", without_url(e)), after: None })?;
        let status = response.status();
        let text = match read_capped(response, self.config.max_reply_bytes).await {
            Ok(t) => t,
            Err(Unread::Transport(why)) => return Err(Attempt::Retry { why, after: None }),
            Err(Unread::Stop(e)) => return Err(Attempt::Stop(e)),
        };
        if status.as_u16() == 429 || status.is_server_error() {
            return Err(Attempt::Retry { why: format!("{url}: HTTP {status}: {}", snippet(&text)), after: None });
        }
        if !status.is_success() {
            return Err(Attempt::Stop(ModelError::NoTokens(format!(
                "{url} answered HTTP {status} ({}); recording tokens reads the prompt's ids from llama-server's \
                 /apply-template and /tokenize",
                snippet(&text)
            ))));
        }
        serde_json::from_str(&text)
            .map_err(|e| Attempt::Stop(ModelError::BadReply(format!("{url}: {e}: {}", snippet(&text)))))
    }
}

/// Why a reply body was not read.
enum Unread {
    /// The connection failed while reading (retried).
    Transport(String),
    /// The body is not one to read: too large, or not text (not retried: the server would send it again).
    Stop(ModelError),
}

/// The body as text, read chunk by chunk and abandoned as soon as it passes `limit` bytes (a declared length over
/// it is refused before anything is read), so an endless or huge reply costs at most `limit` bytes of memory.
async fn read_capped(mut response: reqwest::Response, limit: u64) -> Result<String, Unread> {
    let too_large = || Unread::Stop(ModelError::ReplyTooLarge { limit_bytes: limit });
    if response.content_length().is_some_and(|n| n > limit) {
        return Err(too_large());
    }
    // Chunks are kept as they came and joined once at the end: a growing buffer would double past the limit.
    let (mut chunks, mut total) = (Vec::new(), 0u64);
    loop {
        match response.chunk().await {
            Ok(Some(chunk)) => {
                total += chunk.len() as u64;
                if total > limit {
                    return Err(too_large());
                }
                chunks.push(chunk);
            }
            Ok(None) => break,
            Err(e) => return Err(Unread::Transport(format!("reading the reply: {}", without_url(e)))),
        }
    }
    let mut body = Vec::with_capacity(total as usize);
    for chunk in chunks {
        body.extend_from_slice(&chunk);
    }
    String::from_utf8(body).map_err(|e| {
        Unread::Stop(ModelError::BadReply(format!(
            "the reply is not UTF-8 text (byte {})",
            e.utf8_error().valid_up_to()
        )))
    })
}

/// `GET /models`'s reply; only the ids are read.
#[derive(Deserialize)]
struct ModelList {
    data: Vec<ModelEntry>,
}

#[derive(Deserialize)]
struct ModelEntry {
    id: String,
}

/// llama-server's `GET /props` (its own endpoint, beside `/v1`): only what [`OpenAiClient::check`] uses.
#[derive(Deserialize)]
struct Props {
    #[serde(default)]
    default_generation_settings: Option<SlotSettings>,
    #[serde(default)]
    total_slots: Option<u64>,
    #[serde(default)]
    modalities: Option<Modalities>,
}

#[derive(Deserialize)]
struct SlotSettings {
    /// The context of one slot: `-c` divided by `-np`.
    #[serde(default)]
    n_ctx: Option<u64>,
}

#[derive(Deserialize)]
struct Modalities {
    #[serde(default)]
    vision: Option<bool>,
}

impl OpenAiClient {
    /// What llama-server says of itself, for the llamacpp profile: images it cannot take stop the run now (not at
    /// the first request, with episodes already started), and a slot context too small for the pack is warned of.
    /// A server without `/props` (an older build, a proxy) is not an error: the first request will tell.
    async fn check_props(&self) -> Result<(), ModelError> {
        let root = self.config.base_url.strip_suffix("/v1").unwrap_or(&self.config.base_url);
        let url = format!("{root}/props");
        let Ok(response) = self.quick_get(&url).send().await else { return Ok(()) };
        if !response.status().is_success() {
            return Ok(());
        }
        let Ok(text) = read_capped(response, self.config.max_reply_bytes).await else { return Ok(()) };
        let Ok(props) = serde_json::from_str::<Props>(&text) else { return Ok(()) };
        if self.config.needs_images && props.modalities.and_then(|m| m.vision) == Some(false) {
            return Err(ModelError::Unsuitable {
                message: format!("{url} says it takes no images (modalities.vision is false)"),
                fix: IMAGE_FIX.to_string(),
            });
        }
        let slot = props.default_generation_settings.and_then(|s| s.n_ctx);
        let images = match &self.config.image_probe {
            Some(probe) if self.config.needs_images && slot.is_some() => {
                self.image_tokens(&probe.data_url).await.map(|each| (each, probe.per_request))
            }
            _ => None,
        };
        let image_need = images.map_or(0, |(each, n)| each * u64::from(n));
        if let (Some(slot), Some(text_need)) = (slot, self.config.needs_context_tokens)
            && slot < text_need + image_need
        {
            let needed = text_need + image_need;
            let slots = props.total_slots.unwrap_or(1).max(1);
            let of_images = images.map_or(String::new(), |(each, n)| {
                format!(", {image_need} of them for {n} frames of {each} image tokens by the server's count")
            });
            tracing::warn!(
                "llama-server's per-slot context is {slot} tokens (-c {} over -np {slots}), and this run's longest \
                 request needs about {needed} (prompt and max_tokens{of_images}): requests may be refused or \
                 replies cut off; start llama-server with -c {} or more, or lower -np, max_tokens or history_frames \
                 (or use the log history)",
                slot * slots,
                needed * slots
            );
        }
        Ok(())
    }

    /// The tokens llama-server gives one frame: the prompt count of a one-token request with the frame, less that
    /// of the same request without it. `None` when either request fails (the first turn will tell).
    async fn image_tokens(&self, data_url: &str) -> Option<u64> {
        let url = format!("{}/chat/completions", self.config.base_url);
        let count = |content: serde_json::Value| {
            let body = serde_json::json!({
                "model": self.config.model,
                "max_tokens": 1,
                "messages": [{"role": "user", "content": content}],
            });
            let req = self.http.post(&url).json(&body);
            let req = match &self.config.api_key {
                Some(key) => req.bearer_auth(key),
                None => req,
            };
            async move {
                let response = req.send().await.ok()?;
                if !response.status().is_success() {
                    return None;
                }
                let text = read_capped(response, self.config.max_reply_bytes).await.ok()?;
                serde_json::from_str::<serde_json::Value>(&text).ok()?["usage"]["prompt_tokens"].as_u64()
            }
        };
        let text = serde_json::json!({"type": "text", "text": "x"});
        let image = serde_json::json!({"type": "image_url", "image_url": {"url": data_url}});
        let with = count(serde_json::json!([image, text])).await?;
        let without = count(serde_json::json!([text])).await?;
        with.checked_sub(without)
    }

    /// The server's version where its dialect has an endpoint that says it (vLLM's `/version`, SGLang's
    /// `/get_server_info`, llama-server's `/props` build, Ollama's `/api/version`); `None` when it does not say
    /// (hosted APIs, proxies, older builds). For the run's fingerprint: scores move with the serving stack.
    pub async fn server_version(&self) -> Option<String> {
        let root = self.config.base_url.strip_suffix("/v1").unwrap_or(&self.config.base_url);
        let (path, field) = match self.config.profile {
            ServerProfile::Vllm => ("/version", "version"),
            ServerProfile::Sglang => ("/get_server_info", "version"),
            ServerProfile::Llamacpp => ("/props", "build_info"),
            ServerProfile::Ollama => ("/api/version", "version"),
            ServerProfile::Openai => return None,
        };
        let response = self.quick_get(&format!("{root}{path}")).send().await.ok()?;
        if !response.status().is_success() {
            return None;
        }
        let text = read_capped(response, self.config.max_reply_bytes).await.ok()?;
        let value: serde_json::Value = serde_json::from_str(&text).ok()?;
        let version = match value.get(field)? {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        Some(format!("{} {version}", self.config.profile.as_str()))
    }

    /// A GET of one of the server's own small answers (its model list, its properties), with the key. Those are
    /// instant on every server; a generation timeout (600 s by default) would let a hung server hold the run for an
    /// hour before it says so, so they get at most 30 s.
    fn quick_get(&self, url: &str) -> reqwest::RequestBuilder {
        let timeout = Duration::from_secs_f64(self.config.timeout_secs.clamp(0.001, 30.0));
        let req = self.http.get(url).timeout(timeout);
        match &self.config.api_key {
            Some(key) => req.bearer_auth(key),
            None => req,
        }
    }

    fn backoff(&self) -> impl Iterator<Item = Duration> + use<> {
        ExponentialBuilder::default()
            .with_min_delay(Duration::from_millis(self.config.backoff_min_ms))
            .with_max_delay(Duration::from_millis(self.config.backoff_max_ms))
            .with_max_times(self.config.max_retries as usize)
            .with_jitter()
            .build()
    }

    /// Runs `once` (given the attempt number) until it is done or stops, sleeping the configured backoff, and at
    /// least any `Retry-After`, between tries; `on_retry` hears of each failure that is retried.
    async fn with_retries<T, F: Future<Output = Attempt<T>>>(
        &self,
        mut once: impl FnMut(u32) -> F,
        mut on_retry: impl FnMut(u32, &str),
    ) -> Result<T, GaveUp> {
        let mut delays = self.backoff();
        let mut attempts = 0;
        loop {
            attempts += 1;
            match once(attempts).await {
                Attempt::Done(value) => return Ok(value),
                Attempt::Stop(e) => return Err(GaveUp::Stopped(e)),
                Attempt::Retry { why, after } => {
                    let Some(delay) = delays.next() else {
                        return Err(GaveUp::Exhausted { attempts, last: why });
                    };
                    on_retry(attempts, &why);
                    tokio::time::sleep(after.map_or(delay, |a| a.max(delay))).await;
                }
            }
        }
    }

    /// One `GET /models`: `Ok(Some(ids))`, `Ok(None)` when the server has no usable list, or why not.
    async fn list_models(&self, url: &str) -> Attempt<Option<Vec<String>>> {
        let response = match self.quick_get(url).send().await {
            Ok(r) => r,
            Err(e) => return Attempt::Retry { why: without_url(e), after: None },
        };
        let status = response.status();
        let text = match read_capped(response, self.config.max_reply_bytes).await {
            Ok(t) => t,
            Err(Unread::Transport(why)) => return Attempt::Retry { why, after: None },
            // A list that is not text is no usable list: the first request will tell.
            Err(Unread::Stop(ModelError::BadReply(_))) => return Attempt::Done(None),
            Err(Unread::Stop(e)) => return Attempt::Stop(e),
        };
        if status.as_u16() == 429 || status.is_server_error() {
            return Attempt::Retry { why: format!("HTTP {status}: {}", snippet(&text)), after: None };
        }
        if status.as_u16() == 401 || status.as_u16() == 403 {
            return Attempt::Stop(fatal(status.as_u16(), &text, &self.config));
        }
        // Some servers and proxies have no model list (404, 405, another shape): the first request will tell.
        Attempt::Done(status.is_success().then(|| serde_json::from_str::<ModelList>(&text).ok()).flatten().map(
            |list| {
                let mut ids: Vec<String> = list.data.into_iter().map(|m| m.id).collect();
                ids.sort();
                ids
            },
        ))
    }
}

impl ModelClient for OpenAiClient {
    async fn check(&self) -> Result<(), ModelError> {
        let url = format!("{}/models", self.config.base_url);
        let warn_once = |_: u32, why: &str| {
            if !self.warned_unanswered.swap(true, std::sync::atomic::Ordering::Relaxed) {
                // The retries can take a minute: say what is being waited for.
                tracing::warn!("the model server at {url} did not answer ({why}); retrying");
            }
        };
        let listed = match self.with_retries(|_| self.list_models(&url), warn_once).await {
            Ok(listed) => listed,
            Err(GaveUp::Stopped(e)) => return Err(e),
            Err(GaveUp::Exhausted { attempts, last }) => return Err(ModelError::Unreachable { url, attempts, last }),
        };
        if self.config.profile == ServerProfile::Llamacpp {
            self.check_props().await?;
        }
        // Not an error: Ollama lists `name:latest` and takes `name`, and proxies take aliases they do not list.
        if let Some(ids) = listed
            && !ids.iter().any(|id| id == &self.config.model)
        {
            // Hosted routers list hundreds: name a few.
            let shown = ids.iter().take(10).map(String::as_str).collect::<Vec<_>>().join(", ");
            let more = if ids.len() > 10 { format!(" and {} more", ids.len() - 10) } else { String::new() };
            tracing::warn!(
                "the server at {} lists the models [{shown}]{more}, not the model {:?} asked for; if it does not \
                 serve that name, the first request will stop the run",
                self.config.base_url,
                self.config.model
            );
        }
        Ok(())
    }

    async fn complete(&self, request: &ChatRequest) -> Result<ModelReply, ModelError> {
        // Serialised once; every attempt sends the same bytes.
        let body = match self.config.profile.body_bytes(&self.config.model, request) {
            Ok(b) => bytes::Bytes::from(b),
            Err(e) => return Err(ModelError::Request(e.to_string())),
        };
        let log = |attempts: u32, why: &str| {
            tracing::debug!(episode = %request.episode_id, step = request.step, attempts, %why, "retrying");
        };
        match self.with_retries(|attempts| self.attempt(&body, request, attempts), log).await {
            Ok(reply) => Ok(reply),
            Err(GaveUp::Stopped(e)) => Err(e),
            Err(GaveUp::Exhausted { attempts, last }) => Err(ModelError::Exhausted { attempts, last }),
        }
    }
}

/// A reqwest error without the URL's query (which could carry a key in some set-ups).
fn without_url(e: reqwest::Error) -> String {
    let kind = if e.is_timeout() {
        "timed out"
    } else if e.is_connect() {
        "cannot connect"
    } else {
        "request failed"
    };
    format!("{kind} ({})", e.without_url())
}

/// An OpenAI-style error body's `error.message`, else the start of the body.
fn server_message(text: &str) -> String {
    serde_json::from_str::<serde_json::Value>(text)
        .ok()
        .and_then(|v| v["error"]["message"].as_str().map(str::to_string))
        .unwrap_or_else(|| snippet(text))
}

fn snippet(text: &str) -> String {
    let t: String = text.chars().take(400).collect();
    t.replace('\n', " ")
}

/// The fix for a server that cannot take images.
const IMAGE_FIX: &str = "the server cannot take images: start llama-server with --mmproj (a vision projector), or \
                         set observation = text (the world described in words)";

/// A non-retryable refusal, with the fix for the cases users hit.
fn fatal(status: u16, text: &str, config: &ClientConfig) -> ModelError {
    let lower = text.to_ascii_lowercase();
    let fix = if lower.contains("image input is not supported") || lower.contains("vision") && lower.contains("not") {
        IMAGE_FIX.to_string()
    } else if lower.contains("exceed_context_size") || lower.contains("exceeds the available context size") {
        // llama-server splits -c over its -np slots; a request gets one slot's share.
        "the prompt is longer than one server slot's context: llama-server gives each of its -np slots -c divided by \
         -np tokens; start it with a larger -c or a smaller -np, or lower history_frames"
            .to_string()
    } else if lower.contains("tool_choice") || lower.contains("enable-auto-tool-choice") {
        "start vLLM with --enable-auto-tool-choice --tool-call-parser hermes, or set tools = false so calls are read \
         from text"
            .to_string()
    } else if status == 404
        || lower.contains("model") && (lower.contains("not found") || lower.contains("does not exist"))
    {
        format!(
            "check that the model {:?} is one the server serves (GET {}/models) and that the URL ends in /v1",
            config.model, config.base_url
        )
    } else if status == 401 || status == 403 {
        "set the API key in PRAXIS_API_KEY (or OPENAI_API_KEY, or the variable named by api_key_env)".to_string()
    } else if lower.contains("maximum context length") || lower.contains("too long") {
        "lower max_tokens or history_frames, or start the server with a longer context".to_string()
    } else {
        "fix the request setting the server names above; retrying will not help".to_string()
    };
    ModelError::Fatal { status, message: snippet(text), fix }
}

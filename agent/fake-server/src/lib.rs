//! `FakeModelServer`: an OpenAI-compatible HTTP server on 127.0.0.1 for tests, demos and benchmarks. It is a
//! fake: it runs no model.
//!
//! Modes: **scripted** replays a list of replies (any body, any status, any delay) in order; **per episode** replays
//! each episode's own list, whatever order the episodes run in; **oracle** answers
//! each request with the privileged oracle's next action for that episode (it keeps its own copy of each world,
//! keyed by the `x-praxis-episode` / `x-praxis-step` headers, and caches every answer so retries are idempotent),
//! rendered in a chosen reply shape, so a run through HTTP reaches W = B = 1; for an episode of the skill interface
//! it answers the skill oracle's JSON plans instead ([`plans`]). **Faults** inject 500s, 429s and
//! stalls at a fixed rate (decided by hashing episode, step and attempt, so reproducible) on top of a fixed
//! latency. Every request body is recorded for inspection. In every mode, a request that asks for token ids gets
//! them ([`tokens`]: a fake byte tokenizer and ChatML template, in vLLM's, SGLang's or llama-server's fields), and
//! llama-server's `/apply-template`, `/tokenize` and `/detokenize` answer.

mod hostile;
mod plans;
pub mod tokens;

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::Router;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use praxis_envs::{Action, Env, Policy};
use praxis_episodes::Episode;
use praxis_house::{HouseConfig, HouseWorld, OraclePolicy};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use sha2::{Digest, Sha256};

pub use hostile::Hostile;
pub use tokens::FakeTokens;

/// How the oracle's actions are written out, covering the shapes real servers send.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReplyShape {
    /// vLLM: `reasoning` plus native `tool_calls`, content null.
    ToolCalls,
    /// SGLang / llama.cpp: `reasoning_content` plus `tool_calls`.
    ReasoningContent,
    /// Hermes text: `<think>…</think><tool_call>{json}</tool_call>` in content.
    Hermes,
    /// Qwen3.5 XML after a bare `</think>`.
    QwenXml,
    /// Call text inside `<answer>`.
    AnswerText,
    /// A fenced JSON object in content.
    FencedJson,
}

impl ReplyShape {
    /// Every shape.
    pub const ALL: [ReplyShape; 6] =
        [Self::ToolCalls, Self::ReasoningContent, Self::Hermes, Self::QwenXml, Self::AnswerText, Self::FencedJson];
}

/// One scripted reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScriptedReply {
    /// HTTP status.
    #[serde(default = "ok_status")]
    pub status: u16,
    /// The body: a whole completion, or an error body.
    pub body: Value,
    /// Delay before answering, milliseconds.
    #[serde(default)]
    pub delay_ms: u64,
}

fn ok_status() -> u16 {
    200
}

impl ScriptedReply {
    /// A 200 completion whose assistant message is `message`.
    pub fn message(message: Value, finish_reason: &str) -> Self {
        Self { status: 200, body: completion(message, finish_reason), delay_ms: 0 }
    }

    /// A 200 completion with text content.
    pub fn text(content: &str) -> Self {
        Self::message(json!({"role": "assistant", "content": content}), "stop")
    }
}

/// Injected failures.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Faults {
    /// Fraction of requests that fail, 0–1.
    pub rate: f64,
    /// Latency added to every answer, milliseconds.
    pub latency_ms: u64,
    /// How long a stalled request hangs before failing, milliseconds (longer than the client timeout makes it a
    /// timeout).
    pub stall_ms: u64,
}

/// What the server answers with.
#[derive(Debug, Clone)]
pub enum FakeMode {
    /// Replies in order; the last one repeats when `cycle` is false, the list restarts when true.
    Scripted {
        /// The replies.
        replies: Vec<ScriptedReply>,
        /// Restart the list when it runs out.
        cycle: bool,
    },
    /// Each episode's own replies in order (by the `x-praxis-episode` header), the last one repeating: a script
    /// that does not depend on the order episodes run in.
    PerEpisode {
        /// The replies, by episode id.
        replies: BTreeMap<String, Vec<ScriptedReply>>,
    },
    /// The oracle's next action for each episode.
    Oracle {
        /// The pack's episodes.
        episodes: Vec<Episode>,
        /// How replies are written.
        shape: ReplyShape,
    },
    /// A hostile reply to every chat request (and to `GET /models` too with `on_models`).
    Hostile {
        /// Which.
        kind: Hostile,
        /// Send it for the model list as well (the check a run makes before it starts).
        on_models: bool,
    },
}

/// A request the server received.
#[derive(Debug, Clone)]
pub struct RecordedRequest {
    /// Header `x-praxis-episode`.
    pub episode: Option<String>,
    /// Header `x-praxis-step`.
    pub step: Option<u32>,
    /// Whether an `authorization` header came.
    pub authorized: bool,
    /// The JSON body.
    pub body: Value,
}

struct OracleEpisode {
    world: HouseWorld,
    oracle: OraclePolicy,
    answers: BTreeMap<u32, Action>,
    next_step: u32,
}

/// An episode the oracle mode plays: function calls or skill plans, as the episode's interface says.
enum Played {
    Calls(OracleEpisode),
    Plans(plans::PlanEpisode),
}

/// The oracle's answer to one request.
enum Answer {
    Call(Action),
    Plan(Vec<plans::PlannedSkill>),
}

struct Shared {
    mode: FakeMode,
    faults: Faults,
    counter: Mutex<usize>,
    /// Replies served so far, by episode (the per-episode script).
    served: Mutex<BTreeMap<String, usize>>,
    oracles: Mutex<BTreeMap<String, Arc<Mutex<Played>>>>,
    recorded: Mutex<Vec<RecordedRequest>>,
    record_bodies: bool,
    tokens: FakeTokens,
}

/// A running fake server; it stops when dropped.
pub struct FakeModelServer {
    /// Where it listens.
    pub addr: SocketAddr,
    shared: Arc<Shared>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
}

impl FakeModelServer {
    /// Starts on 127.0.0.1 (port 0 picks a free port). `record_bodies` keeps every request body in memory.
    pub async fn start(mode: FakeMode, faults: Faults, port: u16, record_bodies: bool) -> std::io::Result<Self> {
        Self::start_with_tokens(mode, faults, port, record_bodies, FakeTokens::default()).await
    }

    /// [`FakeModelServer::start`], with the tokens mode's template set by `tokens` (see [`tokens`]).
    pub async fn start_with_tokens(
        mode: FakeMode,
        faults: Faults,
        port: u16,
        record_bodies: bool,
        tokens: FakeTokens,
    ) -> std::io::Result<Self> {
        let shared = Arc::new(Shared {
            mode,
            faults,
            counter: Mutex::new(0),
            served: Mutex::new(BTreeMap::new()),
            oracles: Mutex::new(BTreeMap::new()),
            recorded: Mutex::new(Vec::new()),
            record_bodies,
            tokens,
        });
        let app = Router::new()
            .route("/v1/chat/completions", post(chat))
            .route("/v1/models", get(models))
            .route("/apply-template", post(apply_template))
            .route("/tokenize", post(tokenize))
            .route("/detokenize", post(detokenize))
            .with_state(shared.clone());
        // Request bodies carry frames (~80 KB each, more with history frames): axum's 2 MB default is kept.
        let listener = tokio::net::TcpListener::bind(("127.0.0.1", port)).await?;
        let addr = listener.local_addr()?;
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        tokio::spawn(async move {
            let _ = axum::serve(listener, app)
                .with_graceful_shutdown(async {
                    let _ = rx.await;
                })
                .await;
        });
        Ok(Self { addr, shared, shutdown: Some(tx) })
    }

    /// The base URL, including `/v1`.
    pub fn base_url(&self) -> String {
        format!("http://{}/v1", self.addr)
    }

    /// Requests received so far.
    pub fn recorded(&self) -> Vec<RecordedRequest> {
        self.shared.recorded.lock().map(|r| r.clone()).unwrap_or_default()
    }
}

impl Drop for FakeModelServer {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
    }
}

async fn models(State(shared): State<Arc<Shared>>) -> Response {
    if let FakeMode::Hostile { kind, on_models: true } = shared.mode {
        return kind.respond();
    }
    axum::Json(json!({"object": "list", "data": [{"id": "fake", "object": "model"}]})).into_response()
}

fn header<'a>(headers: &'a HeaderMap, name: &str) -> Option<&'a str> {
    headers.get(name).and_then(|v| v.to_str().ok())
}

/// A number in [0, 1) from the request's identity: faults are reproducible.
fn unit_hash(parts: &[&str]) -> f64 {
    let digest = Sha256::digest(parts.join("\u{0}").as_bytes());
    let mut b = [0u8; 8];
    b.copy_from_slice(&digest[..8]);
    (u64::from_le_bytes(b) >> 11) as f64 / (1u64 << 53) as f64
}

/// A JSON body, or the 400 a server sends for one that is not.
fn json_body(body: &[u8]) -> Result<Value, Response> {
    serde_json::from_slice(body).map_err(bad_json)
}

/// The 400 a server sends for a body that is not JSON.
fn bad_json(e: serde_json::Error) -> Response {
    (StatusCode::BAD_REQUEST, axum::Json(json!({"error": {"message": format!("invalid JSON: {e}")}}))).into_response()
}

async fn apply_template(State(shared): State<Arc<Shared>>, body: axum::body::Bytes) -> Response {
    match json_body(&body) {
        Ok(v) => axum::Json(tokens::apply_template(&v, shared.tokens)).into_response(),
        Err(r) => r,
    }
}

async fn tokenize(body: axum::body::Bytes) -> Response {
    match json_body(&body) {
        Ok(v) => axum::Json(tokens::tokenize_endpoint(&v)).into_response(),
        Err(r) => r,
    }
}

async fn detokenize(body: axum::body::Bytes) -> Response {
    match json_body(&body) {
        Ok(v) => axum::Json(tokens::detokenize_endpoint(&v)).into_response(),
        Err(r) => r,
    }
}

async fn chat(State(shared): State<Arc<Shared>>, headers: HeaderMap, body: axum::body::Bytes) -> Response {
    // The body is always checked to be JSON (read once for the token fields it may ask for), but built into a value
    // only when it is recorded or asks for tokens: the other replies do not depend on it, and a frame's data URL is
    // ~80 KB to copy and free per request, CPU the benchmark's fake would take from the runtime it measures.
    let asked = match tokens::asked(&body) {
        Ok(asked) => asked.filter(|_| !shared.tokens.ignore_requests),
        Err(e) => return bad_json(e),
    };
    let parsed = if shared.record_bodies || asked.is_some() {
        match json_body(&body) {
            Ok(v) => Some(v),
            Err(r) => return r,
        }
    } else {
        None
    };
    // The tokens mode: a request that asks for token ids gets them with every 200 reply.
    let token_request = asked.zip(parsed.clone());
    let respond = |status: StatusCode, reply: Value| -> Response {
        match &token_request {
            Some((asked, request)) if status == StatusCode::OK => {
                axum::Json(tokens::with_tokens(reply, request, *asked, shared.tokens)).into_response()
            }
            _ => (status, axum::Json(reply)).into_response(),
        }
    };
    let episode = header(&headers, "x-praxis-episode").map(str::to_string);
    let step = header(&headers, "x-praxis-step").and_then(|s| s.parse::<u32>().ok());
    let attempt = header(&headers, "x-praxis-attempt").unwrap_or("1").to_string();
    let parsed = parsed.filter(|_| shared.record_bodies);
    if let Some(body) = parsed
        && let Ok(mut r) = shared.recorded.lock()
    {
        r.push(RecordedRequest {
            episode: episode.clone(),
            step,
            authorized: headers.contains_key("authorization"),
            body,
        });
    }
    let f = shared.faults;
    if let Some(fault) = injected_fault(f, episode.as_deref(), step, &attempt).await {
        return fault;
    }
    if f.latency_ms > 0 {
        tokio::time::sleep(Duration::from_millis(f.latency_ms)).await;
    }
    match &shared.mode {
        FakeMode::Scripted { replies, cycle } => {
            let Some(reply) = next_scripted(&shared, replies, *cycle) else {
                return (StatusCode::INTERNAL_SERVER_ERROR, "no scripted replies").into_response();
            };
            if reply.delay_ms > 0 {
                tokio::time::sleep(Duration::from_millis(reply.delay_ms)).await;
            }
            let status = StatusCode::from_u16(reply.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
            respond(status, reply.body)
        }
        FakeMode::PerEpisode { replies } => per_episode_reply(&shared, replies, episode.as_ref(), &respond),
        FakeMode::Hostile { kind, .. } => kind.respond(),
        FakeMode::Oracle { episodes, shape } => oracle_reply(&shared, episodes, *shape, episode, step, &respond).await,
    }
}

/// The oracle's action or plan for the episode and step the headers name, in `shape`.
async fn oracle_reply(
    shared: &Arc<Shared>,
    episodes: &[Episode],
    shape: ReplyShape,
    episode: Option<String>,
    step: Option<u32>,
    respond: &(dyn Fn(StatusCode, Value) -> Response + Sync),
) -> Response {
    let (Some(id), Some(step)) = (episode, step) else {
        return (
            StatusCode::BAD_REQUEST,
            axum::Json(
                json!({"error": {"message": "the oracle fake needs x-praxis-episode and x-praxis-step headers"}}),
            ),
        )
            .into_response();
    };
    let (shared, episodes) = (shared.clone(), episodes.to_vec());
    let answer = tokio::task::spawn_blocking(move || oracle_answer(&shared, &episodes, &id, step)).await;
    match answer {
        Ok(Ok(answer)) => {
            let (message, finish) = match &answer {
                Answer::Call(action) => render(action, shape),
                Answer::Plan(plan) => plans::render_plan(plan, shape),
            };
            respond(StatusCode::OK, completion(message, finish))
        }
        Ok(Err(fault)) => {
            let msg = fault.to_string();
            (StatusCode::BAD_REQUEST, axum::Json(json!({"error": {"message": msg}}))).into_response()
        }
        Err(_) => (StatusCode::INTERNAL_SERVER_ERROR, "oracle task failed").into_response(),
    }
}

/// The injected fault for this request, if its hash falls under the fault rate: a 500, a 429, or a stall then a 503
/// (the same request, attempt for attempt, always gets the same).
async fn injected_fault(f: Faults, episode: Option<&str>, step: Option<u32>, attempt: &str) -> Option<Response> {
    if f.rate <= 0.0 {
        return None;
    }
    let key = [episode.unwrap_or(""), &step.map(|s| s.to_string()).unwrap_or_default(), attempt];
    let u = unit_hash(&key);
    if u >= f.rate {
        return None;
    }
    let kind = u / f.rate; // uniform in [0, 1) again
    if kind < 0.4 {
        return Some(
            (StatusCode::INTERNAL_SERVER_ERROR, axum::Json(json!({"error": {"message": "injected fault"}})))
                .into_response(),
        );
    } else if kind < 0.7 {
        return Some(
            (
                StatusCode::TOO_MANY_REQUESTS,
                [("retry-after", "0")],
                axum::Json(json!({"error": {"message": "injected rate limit"}})),
            )
                .into_response(),
        );
    }
    tokio::time::sleep(Duration::from_millis(f.stall_ms)).await;
    Some((StatusCode::SERVICE_UNAVAILABLE, axum::Json(json!({"error": {"message": "injected stall"}}))).into_response())
}

/// The episode's next scripted reply (its last one repeating).
fn per_episode_reply(
    shared: &Shared,
    replies: &BTreeMap<String, Vec<ScriptedReply>>,
    episode: Option<&String>,
    respond: &(dyn Fn(StatusCode, Value) -> Response + Sync),
) -> Response {
    let script = episode.and_then(|id| replies.get(id));
    let Some((id, script)) = episode.zip(script) else {
        let message = format!("no script for episode {episode:?} (x-praxis-episode)");
        return (StatusCode::BAD_REQUEST, axum::Json(json!({"error": {"message": message}}))).into_response();
    };
    let n = match shared.served.lock() {
        Ok(mut served) => {
            let n = served.entry(id.clone()).or_insert(0);
            *n += 1;
            *n - 1
        }
        Err(_) => return (StatusCode::INTERNAL_SERVER_ERROR, "poisoned").into_response(),
    };
    match script.get(n.min(script.len().saturating_sub(1))) {
        Some(reply) => {
            let status = StatusCode::from_u16(reply.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
            respond(status, reply.body.clone())
        }
        None => (StatusCode::INTERNAL_SERVER_ERROR, "an empty script").into_response(),
    }
}

/// The next scripted reply (cycling, or the last one repeating).
fn next_scripted(shared: &Shared, replies: &[ScriptedReply], cycle: bool) -> Option<ScriptedReply> {
    let mut n = shared.counter.lock().ok()?;
    let i = if cycle { *n % replies.len().max(1) } else { (*n).min(replies.len().saturating_sub(1)) };
    *n += 1;
    replies.get(i).cloned()
}

/// Why the oracle fake has no answer for a request.
#[derive(Debug, thiserror::Error)]
pub enum OracleFault {
    /// The fake's own copy of the world failed.
    #[error(transparent)]
    World(#[from] praxis_envs::EnvError),
    /// The request names an episode the pack does not hold.
    #[error("unknown episode {id}")]
    UnknownEpisode {
        /// The id asked for.
        id: String,
    },
    /// A skill episode without a goal.
    #[error("{id} has no goal to plan for")]
    NoGoal {
        /// The episode.
        id: String,
    },
    /// The skill oracle planned a skill the episode's list does not hold.
    #[error("no skill {skill}")]
    NoSkill {
        /// The skill.
        skill: String,
    },
    /// No plan of the oracle's starts at the step asked for.
    #[error("no plan starts at skill step {step}")]
    NoPlan {
        /// The skill step, from 1.
        step: u32,
    },
    /// The oracle's episode ended before the step asked for.
    #[error("no oracle answer for step {step}")]
    NoAnswer {
        /// The step, from 1.
        step: u32,
    },
    /// A thread panicked while it held the fake's state.
    #[error("lock poisoned")]
    Poisoned,
}

/// The oracle's action (or plan) for (episode, step), computed once and cached.
fn oracle_answer(shared: &Shared, episodes: &[Episode], id: &str, step: u32) -> Result<Answer, OracleFault> {
    let slot = {
        let mut map = shared.oracles.lock().map_err(|_| OracleFault::Poisoned)?;
        if let Some(s) = map.get(id) {
            s.clone()
        } else {
            let e = episodes
                .iter()
                .find(|e| e.id == id)
                .ok_or_else(|| OracleFault::UnknownEpisode { id: id.to_string() })?;
            if e.interface == praxis_episodes::import_eb::SKILLS {
                let s = Arc::new(Mutex::new(Played::Plans(plans::PlanEpisode::start(e)?)));
                map.insert(id.to_string(), s.clone());
                return plan_answer(&s, step);
            }
            let mut world = HouseWorld::new(HouseConfig::default());
            world.reset(&e.task(), 0)?;
            let oracle = e.oracle();
            let s = Arc::new(Mutex::new(Played::Calls(OracleEpisode {
                world,
                oracle,
                answers: BTreeMap::new(),
                next_step: 1,
            })));
            map.insert(id.to_string(), s.clone());
            s
        }
    };
    plan_answer(&slot, step)
}

fn plan_answer(slot: &Mutex<Played>, step: u32) -> Result<Answer, OracleFault> {
    let mut played = slot.lock().map_err(|_| OracleFault::Poisoned)?;
    let ep = match &mut *played {
        Played::Plans(p) => return p.plan_at(step).map(Answer::Plan),
        Played::Calls(ep) => ep,
    };
    while ep.next_step <= step {
        let state = ep.world.world_state()?;
        let action = ep.oracle.next_action(&state);
        let step_result = ep.world.step(&action);
        let n = ep.next_step;
        ep.answers.insert(n, action);
        ep.next_step += 1;
        if step_result.is_err() {
            break;
        }
    }
    ep.answers.get(&step).cloned().map(Answer::Call).ok_or(OracleFault::NoAnswer { step })
}

fn completion(message: Value, finish_reason: &str) -> Value {
    json!({
        "id": "chatcmpl-fake",
        "object": "chat.completion",
        "model": "fake",
        "choices": [{"index": 0, "message": message, "finish_reason": finish_reason}],
        "usage": {"prompt_tokens": 1000, "completion_tokens": 40, "total_tokens": 1040}
    })
}

fn arguments(action: &Action) -> Value {
    match action {
        Action::Navigate { direction, steps } => json!({"direction": direction.as_str(), "steps": steps}),
        Action::InteractPixel { verb, x, y } => json!({"verb": verb.as_str(), "x": x, "y": y}),
        Action::Report { status, answer } => match answer {
            Some(a) => json!({"status": status.as_str(), "answer": a}),
            None => json!({"status": status.as_str()}),
        },
        Action::Skill { id } => json!({"id": id}),
        Action::Drop => json!({}),
    }
}

/// A native tool call of `name` with `args`, the thought in the field `shape` puts it in: vLLM's `reasoning` with
/// null content, or SGLang's and llama.cpp's `reasoning_content` with empty content (the two tool-call shapes).
fn tool_call_message(name: &str, args: &Value, thought: &str, shape: ReplyShape) -> (Value, &'static str) {
    let call = json!({"id": "call_0", "type": "function", "function": {"name": name, "arguments": args.to_string()}});
    let message = match shape {
        ReplyShape::ReasoningContent => {
            json!({"role": "assistant", "content": "", "reasoning_content": thought, "tool_calls": [call]})
        }
        _ => json!({"role": "assistant", "content": null, "reasoning": thought, "tool_calls": [call]}),
    };
    (message, "tool_calls")
}

/// Writes an action as an assistant message in `shape`.
pub fn render(action: &Action, shape: ReplyShape) -> (Value, &'static str) {
    let name = action.function_name();
    let args = arguments(action);
    let thought = format!("The next step is {action}.");
    match shape {
        ReplyShape::ToolCalls | ReplyShape::ReasoningContent => tool_call_message(name, &args, &thought, shape),
        ReplyShape::Hermes => {
            let text = format!(
                "<think>{thought}</think>\n<tool_call>\n{}\n</tool_call>",
                json!({"name": name, "arguments": args})
            );
            (json!({"role": "assistant", "content": text}), "stop")
        }
        ReplyShape::QwenXml => {
            let mut params = String::new();
            if let Some(map) = args.as_object() {
                for (k, v) in map {
                    let v = v.as_str().map_or_else(|| v.to_string(), str::to_string);
                    params.push_str(&format!("<parameter={k}>\n{v}\n</parameter>\n"));
                }
            }
            let text =
                format!("{thought}\n</think>\n\n<tool_call>\n<function={name}>\n{params}</function>\n</tool_call>");
            (json!({"role": "assistant", "content": text}), "stop")
        }
        ReplyShape::AnswerText => (
            json!({"role": "assistant", "content": format!("<think>{thought}</think>\n<answer>{action}</answer>")}),
            "stop",
        ),
        ReplyShape::FencedJson => {
            let text = format!("Here is my action.\n```json\n{}\n```", json!({"name": name, "arguments": args}));
            (json!({"role": "assistant", "content": text}), "stop")
        }
    }
}

//! praxis-serve: praxis's worlds as an environment server for trainers, over OpenEnv's protocol
//! (meta-pytorch/OpenEnv; `openenv-core` on PyPI), so that OpenEnv's own client, and the trainers built on it,
//! drive a praxis episode as they drive any OpenEnv env: `reset`, `step`, `state` over one WebSocket session per
//! client at `/ws`, one env per session from a pool, at most `max_sessions` at once.
//!
//! A served episode runs through the same episode loop as `praxis run` ([`praxis_agent::episode_loop`]): the
//! client is the actor ([`remote`]), shown each turn the request a model would be sent and answering with a
//! model's reply, one function call or a skill plan ([`wire`]). Budgets, invalid-action caps, goal checks,
//! scoring and recordings are therefore the loop's own, and an episode played through the server scores exactly
//! as the same actions played by `praxis run`. Every play is written into a run directory like a run's
//! ([`served_run`]) as it ends.
//!
//! Threading: axum on tokio; each session is a task, each play a task of its own running the loop, whose
//! simulator calls go to the env threads as a run's do. Failure rules: a malformed message or an action outside
//! the episode's interface is answered with OpenEnv's error and the session goes on; an env that fails ends its
//! play errored (told to that session only) and is replaced from the factory; a client that goes, or a server
//! that stops, ends the play in progress errored, written, its recording closed.

pub mod observation;
pub mod remote;
pub mod served_run;
mod session;
pub mod wire;

use std::collections::HashMap;
use std::future::Future;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::Router;
use axum::extract::State;
use axum::extract::ws::{Message, WebSocketUpgrade};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use praxis_agent::actor::ModelSettings;
use praxis_agent::client::ServerProfile;
use praxis_agent::env_pool::{EnvPool, EnvStartError};
use praxis_agent::env_threads::EnvCalls;
use praxis_agent::episode_loop::{FinishedEpisode, LogFrames};
use praxis_agent::results::EpisodeResult;
use praxis_agent::run_dir::{RunDirError, RunManifest};
use praxis_envs::EnvFactory;
use praxis_episodes::Episode;
use praxis_episodes::record::RecordMode;
use serde_json::json;
use tokio::sync::{Semaphore, watch};

pub use observation::RewardKind;

use served_run::ServedRun;
use wire::{ErrorCode, ResetRequest, WireError};

/// What a server serves, and how.
pub struct ServeOptions {
    /// The episodes served, in pack order.
    pub episodes: Vec<Episode>,
    /// How the request each turn shows is built and how replies are read (a run's model settings).
    pub settings: ModelSettings,
    /// The dialect of the request bodies shown.
    pub profile: ServerProfile,
    /// The model name written into them.
    pub model: String,
    /// Which reward steps return.
    pub reward: RewardKind,
    /// The backend.
    pub env: EnvFactory,
    /// Threads for env calls.
    pub env_threads: usize,
    /// What each play records under `out/episodes/`.
    pub record: RecordMode,
    /// Recorded frames smaller than the client's.
    pub log_frames: Option<LogFrames>,
    /// Sessions open at once; the next is refused with `CAPACITY_REACHED`.
    pub max_sessions: usize,
    /// A session with no message for this long is closed (its play ended as abandoned).
    pub idle_timeout_secs: f64,
    /// The largest message read from a client, bytes.
    pub max_message_bytes: usize,
    /// The run directory's manifest (its pack names the seeds, as a run's do, and the recordings; its actor is the
    /// served agent).
    pub manifest: RunManifest,
    /// The run directory.
    pub out: PathBuf,
}

/// Why a server could not start or finish.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The run directory cannot be used.
    #[error(transparent)]
    Dir(#[from] RunDirError),
    /// The backend could not start.
    #[error(transparent)]
    Env(#[from] EnvStartError),
    /// Nothing to serve.
    #[error("no episodes to serve: the pack (or the families chosen) holds none")]
    NoEpisodes,
    /// The listener failed.
    #[error("serving on {addr}: {source}")]
    Io {
        /// The address.
        addr: String,
        /// Why.
        source: std::io::Error,
    },
}

/// What a server played, once it stopped.
#[derive(Debug)]
pub struct ServedReport {
    /// Every play's row, in pack order (each episode's plays in order).
    pub results: Vec<EpisodeResult>,
    /// Sessions still open when the server stopped waiting for them.
    pub sessions_left: usize,
}

/// What every session shares.
struct Shared {
    manifest: RunManifest,
    episodes: Vec<Episode>,
    by_id: HashMap<String, usize>,
    next: AtomicUsize,
    settings: ModelSettings,
    profile: ServerProfile,
    model: String,
    reward: RewardKind,
    pool: EnvPool,
    calls: EnvCalls,
    record: RecordMode,
    log_frames: Option<LogFrames>,
    recordings: PathBuf,
    run: Mutex<ServedRun>,
    slots: Arc<Semaphore>,
    max_sessions: usize,
    idle_timeout_secs: f64,
    max_message_bytes: usize,
    stop: watch::Receiver<bool>,
}

impl Shared {
    /// The episode a reset asks for, with its place among those served.
    fn pick(&self, request: &ResetRequest) -> Result<(usize, &Episode), WireError> {
        let n = self.episodes.len();
        let index = match (&request.episode_id, request.seed) {
            (Some(id), _) => *self.by_id.get(id).ok_or_else(|| {
                let first = self.episodes.first().map_or("", |e| e.id.as_str());
                WireError::new(
                    ErrorCode::ValidationError,
                    format!(
                        "no episode {id:?} is served ({n} episodes of pack {}, e.g. {first:?})",
                        self.manifest.pack
                    ),
                )
            })?,
            (None, Some(seed)) => (seed % n as u64) as usize,
            (None, None) => self.next.fetch_add(1, Ordering::Relaxed) % n,
        };
        Ok((index, &self.episodes[index]))
    }

    /// Writes a finished play; a failure is logged (the play's client still gets its end).
    fn write(&self, finished: &FinishedEpisode) {
        let written = match self.run.lock() {
            Ok(mut run) => run.write(finished).map_err(|e| e.to_string()),
            Err(_) => Err("the run directory's writer panicked".to_string()),
        };
        if let Err(e) = written {
            tracing::error!(play = %finished.result.id, "the play's row could not be written: {e}");
        }
    }
}

/// A server ready to serve: its backend started (one env made) and its run directory made, so that whatever
/// would stop it has stopped it before it says it is listening.
pub struct Server {
    shared: Arc<Shared>,
    stop_tx: watch::Sender<bool>,
}

impl Server {
    /// Checks `options`, makes one env and the run directory.
    pub async fn new(options: ServeOptions) -> Result<Self, ServeError> {
        if options.episodes.is_empty() {
            return Err(ServeError::NoEpisodes);
        }
        let pool = EnvPool::new(options.env.clone());
        let calls = pool.calls(options.env_threads)?;
        pool.warm().await?;
        let run = ServedRun::create(&options.out, &options.manifest)?;
        let recordings = options.out.join("episodes");
        if options.record != RecordMode::None {
            std::fs::create_dir_all(&recordings)
                .map_err(|source| RunDirError::Io { path: recordings.clone(), source })?;
        }
        let (stop_tx, stop) = watch::channel(false);
        let by_id = options.episodes.iter().enumerate().map(|(i, e)| (e.id.clone(), i)).collect();
        let max_sessions = options.max_sessions.max(1);
        let shared = Arc::new(Shared {
            episodes: options.episodes,
            by_id,
            next: AtomicUsize::new(0),
            settings: options.settings,
            profile: options.profile,
            model: options.model,
            reward: options.reward,
            pool,
            calls,
            record: options.record,
            log_frames: options.log_frames,
            recordings,
            run: Mutex::new(run),
            slots: Arc::new(Semaphore::new(max_sessions)),
            max_sessions,
            idle_timeout_secs: options.idle_timeout_secs,
            max_message_bytes: options.max_message_bytes,
            stop,
            manifest: options.manifest,
        });
        Ok(Self { shared, stop_tx })
    }

    /// Serves on `listener` until `shutdown` resolves; then ends every play in progress (written errored as
    /// abandoned, recordings closed), waits up to 30 s for the sessions to go, and rewrites the rows in pack order.
    pub async fn serve(
        self,
        listener: tokio::net::TcpListener,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> Result<ServedReport, ServeError> {
        let Self { shared, stop_tx } = self;
        let max_sessions = shared.max_sessions;
        let addr = listener.local_addr().map(|a| a.to_string()).unwrap_or_default();
        axum::serve(listener, router(Arc::clone(&shared)))
            .with_graceful_shutdown(async move {
                shutdown.await;
                let _ = stop_tx.send(true);
            })
            .await
            .map_err(|source| ServeError::Io { addr, source })?;
        // The sessions hold the slots: all back means every session has written its play and gone.
        let all = u32::try_from(max_sessions).unwrap_or(u32::MAX);
        let sessions_left = match tokio::time::timeout(Duration::from_secs(30), shared.slots.acquire_many(all)).await {
            Ok(_) => 0,
            Err(_) => max_sessions - shared.slots.available_permits(),
        };
        let results = shared.run.lock().map_err(|_| RunDirError::WriterPanicked)?.finalise()?;
        Ok(ServedReport { results, sessions_left })
    }
}

fn router(shared: Arc<Shared>) -> Router {
    Router::new()
        .route("/ws", get(ws))
        .route("/health", get(|| async { axum::Json(json!({"status": "healthy"})) }))
        .route("/metadata", get(metadata))
        .route("/schema", get(|| async { axum::Json(schema()) }))
        .route("/reset", post(stateless))
        .route("/step", post(stateless))
        .route("/state", get(stateless))
        .with_state(shared)
}

async fn ws(State(shared): State<Arc<Shared>>, upgrade: WebSocketUpgrade) -> Response {
    let limit = shared.max_message_bytes;
    upgrade.max_message_size(limit).max_frame_size(limit).on_upgrade(move |mut socket| async move {
        // As OpenEnv's server does: the connection is accepted, told why, and closed.
        let Ok(permit) = Arc::clone(&shared.slots).try_acquire_owned() else {
            let (active, max) = (shared.max_sessions, shared.max_sessions);
            let text = wire::error_text(
                ErrorCode::CapacityReached,
                &format!("Server at capacity: {active}/{max} sessions are open (the server's session limit)"),
                Some(json!({"active_sessions": active, "max_sessions": max})),
            );
            let _ = socket.send(Message::Text(text.into())).await;
            // Closed only after the client's first message (or a few seconds): closed at once, a client that
            // sends before it reads (OpenEnv's does) meets a closed socket instead of the reason.
            let _ = tokio::time::timeout(Duration::from_secs(5), socket.recv()).await;
            let _ = socket.send(Message::Close(None)).await;
            return;
        };
        session::run(socket, shared).await;
        drop(permit);
    })
}

async fn metadata(State(shared): State<Arc<Shared>>) -> impl IntoResponse {
    axum::Json(json!({
        "name": format!("praxis:{}", shared.manifest.pack),
        "description": format!(
            "praxis's episodes of pack {} ({} episodes): an embodied agent acts on egocentric frames by function \
             calls or numbered skills; rewards: {}",
            shared.manifest.pack,
            shared.episodes.len(),
            shared.reward.as_str()
        ),
        "readme_content": null,
        "version": env!("CARGO_PKG_VERSION"),
        "author": "praxis",
        "documentation_url": null,
    }))
}

/// OpenEnv's HTTP `/reset` and `/step` make a fresh env per request: an episode that spans steps cannot be played
/// that way, so praxis says where its sessions are.
async fn stateless() -> Response {
    let detail = "praxis episodes are stateful: play them over the WebSocket session at /ws (OpenEnv's EnvClient, \
                  GenericEnvClient and SyncEnvClient use it)";
    (StatusCode::BAD_REQUEST, axum::Json(json!({"detail": detail}))).into_response()
}

/// The JSON schemas of a step's action, an observation and the state (OpenEnv's `/schema`).
fn schema() -> serde_json::Value {
    let nullable = |t: &str| json!({"type": [t, "null"]});
    let interfaces = praxis_agent::interface::ALL;
    let shortcuts: Vec<_> = interfaces.iter().filter_map(|i| i.shortcut()).collect();
    let mut properties = serde_json::Map::new();
    properties.insert(
        "message".into(),
        json!({"type": "object", "description": "choices[0].message of a chat completion: content, tool_calls, reasoning_content"}),
    );
    for s in &shortcuts {
        properties.insert(s.key().into(), s.schema());
    }
    properties.insert("metadata".into(), json!({"type": "object"}));
    let forms: Vec<String> = shortcuts.iter().map(|s| format!("{} ({})", s.key(), s.shape())).collect();
    let one_of: Vec<_> =
        std::iter::once("message").chain(shortcuts.iter().map(|s| s.key())).map(|k| json!({"required": [k]})).collect();
    let names: Vec<&str> = interfaces.iter().map(|i| i.name()).collect();
    json!({
        "action": {
            "title": "PraxisAction",
            "description": format!("exactly one of: message (a model's reply, read as praxis run reads one), {}", forms.join(", ")),
            "type": "object",
            "properties": properties,
            "oneOf": one_of
        },
        "observation": {
            "title": "PraxisObservation",
            "type": "object",
            "properties": {
                "episode_id": {"type": "string"}, "play_id": {"type": "string"}, "family": {"type": "string"},
                "interface": {"type": "string", "enum": names}, "instruction": {"type": "string"},
                "step": {"type": "integer"}, "max_steps": {"type": "integer"}, "max_invalid": nullable("integer"),
                "image": {"type": ["string", "null"], "description": "the frame, base64"},
                "image_mime": nullable("string"), "text": nullable("string"),
                "available_actions": {"type": "array", "description": "the tool schema, or the numbered skills"},
                "executed": {"type": "array", "items": {"type": "object", "properties": {"action": {"type": "string"}, "feedback": nullable("string")}}},
                "request": {"type": ["object", "null"], "description": "the chat-completions body praxis run would send for this turn"},
                "info": {"type": "object", "properties": {"result": {"type": ["object", "null"]}, "error": nullable("string")}}
            }
        },
        "state": {
            "title": "PraxisState",
            "type": "object",
            "properties": {
                "episode_id": nullable("string"), "play_id": {"type": "string"}, "step_count": {"type": "integer", "minimum": 0},
                "pack": {"type": "string"}, "family": {"type": "string"}, "interface": {"type": "string"},
                "max_steps": {"type": "integer"}, "done": {"type": "boolean"}, "result": {"type": ["object", "null"]}
            }
        }
    })
}

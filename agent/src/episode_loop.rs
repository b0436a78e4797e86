//! The closed loop for one episode: observe → prompt → model → parse → act, until report, budget or give-up.
//!
//! Simulator calls (reset, step, world state, frame encoding) run on tokio's blocking pool, so a slow world never
//! stalls model calls; everything else is async. An unparseable reply is an invalid step: recorded with the raw
//! reply, counted, explained to the model on the next turn, and charged to the budget; it is never replaced by a
//! guessed action. A model or env error ends the episode as `errored`; a fatal model error (one that no retry can
//! fix) is handed up so the runner can stop the run.

use std::sync::Arc;

use praxis_envs::{Action, Env, Observation, Predicate, WorldState};
use praxis_episodes::Episode;
use praxis_episodes::record::{EpisodeHeader, ModelExchange, RecordedStep, RecordingSink, RecordingSummary};
use serde::{Deserialize, Serialize};

use crate::client::{ChatRequest, ModelClient, ModelError, Sampling};
use crate::parse::{ReplyErrorKind, parse_reply};
use crate::prompt::{PastStep, PromptConfig, Turn, build_messages};
use crate::results::EpisodeResult;
use crate::score::{EpisodeEvidence, GivenReport, score_episode};

/// How the loop behaves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopConfig {
    /// Prompt settings.
    pub prompt: PromptConfig,
    /// Decoding settings.
    pub sampling: Sampling,
    /// Offer the tool schema (off: calls are read from text).
    pub tools: bool,
    /// Execute every call of a reply in order (EmbodiedBench-style plans) instead of the first only.
    pub plan_mode: bool,
    /// End the episode after this many unusable replies in a row.
    pub max_consecutive_invalid: u32,
}

impl Default for LoopConfig {
    fn default() -> Self {
        Self {
            prompt: PromptConfig::default(),
            sampling: Sampling::default(),
            tools: true,
            plan_mode: false,
            max_consecutive_invalid: 10,
        }
    }
}

/// One step of the trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepTrace {
    /// 1-based step.
    pub step: u32,
    /// The turn's prompt text (images left out).
    pub prompt: String,
    /// The reply exactly as received (content and tool calls).
    pub raw_reply: Option<String>,
    /// The model's reasoning.
    pub reasoning: Option<String>,
    /// The server's finish reason.
    pub finish_reason: Option<String>,
    /// The action executed, in canonical text.
    pub action: Option<String>,
    /// Why the reply could not be used.
    pub reply_error: Option<ReplyErrorKind>,
    /// Whether the step counts as valid (a usable reply the world accepted).
    pub valid: bool,
    /// The world's reason for refusing the action.
    pub reason: Option<String>,
    /// Each goal atom after the step, by its text form.
    pub predicates: Vec<(String, bool)>,
    /// The goal after the step.
    pub goal: Option<bool>,
    /// BLAKE3 of the frame after the step.
    pub frame_blake3: String,
    /// Model latency, milliseconds (0 for the later actions of a plan).
    pub latency_ms: u64,
    /// Prompt tokens of the call.
    pub prompt_tokens: u64,
    /// Completion tokens of the call.
    pub completion_tokens: u64,
    /// HTTP attempts the call took.
    pub attempts: u32,
}

/// A finished episode.
#[derive(Debug, Clone)]
pub struct EpisodeRecord {
    /// The results row.
    pub result: EpisodeResult,
    /// Every step.
    pub trace: Vec<StepTrace>,
    /// A fatal model error: the run must stop.
    pub fatal: Option<ModelError>,
}

/// Runs `f` on the env on the blocking pool. `None` when the env panicked (it is then gone).
async fn on_env<T: Send + 'static>(
    env: Box<dyn Env>,
    f: impl FnOnce(&mut dyn Env) -> T + Send + 'static,
) -> Option<(Box<dyn Env>, T)> {
    tokio::task::spawn_blocking(move || {
        let mut env = env;
        let out = f(env.as_mut());
        (env, out)
    })
    .await
    .ok()
}

/// What the loop needs after each env call, computed on the blocking pool. The frame itself is not kept: once
/// encoded and hashed it is dropped there, so a rendering env can reuse its buffer for the next frame.
struct Seen {
    /// Width and height of the frame.
    frame_size: [u32; 2],
    /// The world's text description.
    text: Option<String>,
    /// The frame encoded for the model (or why it could not be encoded).
    encoded: Result<crate::frame_encode::EncodedFrame, String>,
    /// The frame encoded for the log, when it is kept differently from the model's copy.
    logged: Option<Result<crate::frame_encode::EncodedFrame, String>>,
    /// BLAKE3 of the frame.
    frame_blake3: String,
    world: WorldState,
    valid: bool,
    reason: Option<String>,
}

fn observe(
    e: &mut dyn Env,
    obs: Observation,
    valid: bool,
    reason: Option<String>,
    format: crate::frame_encode::ImageFormat,
    log: Option<LogFrames>,
) -> Result<Seen, String> {
    let encoded = crate::frame_encode::encode_frame(&obs.frame, format);
    let logged = log.map(|l| crate::frame_encode::encode_log_frame(&obs.frame, l.scale, l.jpeg_quality));
    let frame_blake3 = obs.frame.blake3_hex();
    let world = e.world_state().map_err(|x| x.to_string())?;
    let frame_size = [obs.frame.width, obs.frame.height];
    Ok(Seen { frame_size, text: obs.text, encoded, logged, frame_blake3, world, valid, reason })
}

impl Seen {
    /// The frame as the log keeps it: the model's bytes, or the smaller copy `LogFrames` asks for.
    fn log_bytes(&self) -> (&[u8], &'static str) {
        let pick = self.logged.as_ref().unwrap_or(&self.encoded);
        pick.as_ref().map_or((&[][..], "jpeg"), |e| (e.bytes.as_slice(), e.format()))
    }
}

/// How recordings keep frames when not as the model saw them: downscaled by `scale` (1, 2, 4: a box filter) and
/// JPEG-encoded at `jpeg_quality`. The frame hash recorded is always of the frame the model saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct LogFrames {
    /// Divide width and height by this.
    pub scale: u32,
    /// JPEG quality, 1 to 100.
    pub jpeg_quality: u8,
}

fn evaluate(goal: Option<&Predicate>, world: &WorldState) -> (Vec<(String, bool)>, Option<bool>) {
    let Some(goal) = goal else { return (Vec::new(), None) };
    let atoms = goal.atoms().into_iter().map(|a| (a.to_string(), a.eval(world).unwrap_or(false))).collect();
    (atoms, Some(goal.eval(world).unwrap_or(false)))
}

/// Where an episode is recorded, with what the header needs.
pub struct Recorder {
    /// The sink (an MCAP file).
    pub sink: Box<dyn RecordingSink>,
    /// Pack name.
    pub pack: String,
    /// Pack SHA-256.
    pub pack_sha256: String,
    /// Frames for the log as the model saw them (`None`), or smaller.
    pub log_frames: Option<LogFrames>,
}

impl Recorder {
    /// Writes through the sink; on the first failure reports it once and stops recording (the episode goes on).
    fn send(
        slot: &mut Option<Recorder>,
        id: &str,
        f: impl FnOnce(&mut dyn RecordingSink) -> Result<(), praxis_episodes::record::RecordError>,
    ) {
        if let Some(r) = slot.as_mut()
            && let Err(e) = f(r.sink.as_mut())
        {
            tracing::warn!(episode = id, "recording stopped: {e}");
            *slot = None;
        }
    }
}

fn recorded_step(t: &StepTrace, action: Option<&Action>, images: u32, world: &WorldState) -> RecordedStep {
    RecordedStep {
        agent: world.agent,
        step: t.step,
        action: action.cloned(),
        valid: t.valid,
        reason: t.reason.clone(),
        predicates: t.predicates.clone(),
        goal: t.goal,
        frame_blake3: t.frame_blake3.clone(),
        model: (t.attempts > 0).then(|| ModelExchange {
            request_text: t.prompt.clone(),
            images,
            raw_reply: t.raw_reply.clone(),
            reasoning: t.reasoning.clone(),
            finish_reason: t.finish_reason.clone(),
            reply_error: t.reply_error.as_ref().map(|k| k.to_string()),
        }),
    }
}

/// Runs one episode; returns the env (for reuse) when it survived.
pub async fn run_model_episode<C: ModelClient>(
    client: &C,
    env: Box<dyn Env>,
    episode: &Episode,
    seed: u64,
    config: &LoopConfig,
    mut recorder: Option<Recorder>,
) -> (Option<Box<dyn Env>>, EpisodeRecord) {
    let images_per_request = if config.prompt.observation == crate::prompt::ObservationMode::Text {
        0
    } else {
        1 + config.prompt.history_frames as u32
    };
    let image_format = config.prompt.image_format;
    let log_frames = recorder.as_ref().and_then(|r| r.log_frames);
    let mut trace: Vec<StepTrace> = Vec::new();
    let mut history: Vec<PastStep> = Vec::new();
    // Data URLs of the frames before the last `history_frames` actions, oldest first (each encoded once).
    let mut past_images: Vec<Arc<String>> = Vec::new();
    let mut goal_trace: Vec<bool> = Vec::new();
    let mut report: Option<GivenReport> = None;
    let mut error: Option<String> = None;
    let mut fatal: Option<ModelError> = None;
    let mut reply_error: Option<String> = None;
    let mut consecutive_invalid = 0;
    let limits = praxis_envs::ActionLimits { max_navigate_steps: config.prompt.max_steps_per_move };

    // Observe the start.
    let task = episode.task();
    let env_name = env.name().to_string();
    let first = on_env(env, move |e| {
        let obs = e.reset(&task, seed).map_err(|x| x.to_string())?;
        observe(e, obs, true, None, image_format, log_frames)
    })
    .await;
    let (mut env, mut seen) = match first {
        Some((env, Ok(seen))) => (Some(env), seen),
        Some((env, Err(e))) => return (Some(env), finish(episode, trace, goal_trace, None, Some(e), None)),
        None => {
            return (None, finish(episode, trace, goal_trace, None, Some("the env panicked on reset".into()), None));
        }
    };
    let (atoms0, goal0) = evaluate(episode.goal.as_ref(), &seen.world);
    goal_trace.extend(goal0);
    if let Some(r) = recorder.as_ref() {
        let header = EpisodeHeader {
            pack: r.pack.clone(),
            pack_sha256: r.pack_sha256.clone(),
            env: env_name.clone(),
            seed,
            frame_blake3: seen.frame_blake3.clone(),
            predicates: atoms0,
            goal: goal0,
            agent: seen.world.agent,
            frame_size: Some(seen.frame_size),
            episode: episode.clone(),
        };
        let (bytes, format) = seen.log_bytes();
        Recorder::send(&mut recorder, &episode.id, |s| s.header(&header, bytes, format));
    }

    let mut steps = 0u32;
    'episode: while steps < episode.max_steps {
        let step_no = steps + 1;
        // Prompt.
        let url = match &seen.encoded {
            Ok(e) => Arc::new(e.data_url()),
            Err(e) => {
                error = Some(format!("encoding the frame: {e}"));
                break;
            }
        };
        past_images.push(Arc::clone(&url));
        let turn = Turn {
            instruction: &episode.instruction,
            step: step_no,
            max_steps: episode.max_steps,
            history: &history,
            images: &past_images,
            observation_text: seen.text.as_deref(),
            reply_error: reply_error.as_deref(),
        };
        let (messages, prompt_text) = build_messages(&config.prompt, &turn);
        past_images.pop(); // the current frame joins the history only when an action is taken on it
        let request = ChatRequest {
            messages,
            tools: config.tools,
            sampling: config.sampling.clone(),
            seed: seed.wrapping_add(u64::from(step_no)),
            episode_id: episode.id.clone(),
            step: step_no,
        };

        // Model.
        let reply = match client.complete(&request).await {
            Ok(r) => r,
            Err(e) => {
                error = Some(e.to_string());
                if matches!(e, ModelError::Fatal { .. }) {
                    fatal = Some(e);
                }
                break;
            }
        };
        let mut step_trace = StepTrace {
            step: step_no,
            prompt: prompt_text,
            raw_reply: None,
            reasoning: None,
            finish_reason: reply.finish_reason.clone(),
            action: None,
            reply_error: None,
            valid: false,
            reason: None,
            predicates: Vec::new(),
            goal: None,
            frame_blake3: seen.frame_blake3.clone(),
            latency_ms: reply.latency_ms,
            prompt_tokens: reply.usage.prompt_tokens,
            completion_tokens: reply.usage.completion_tokens,
            attempts: reply.attempts,
        };

        // Parse.
        let parsed = match parse_reply(&reply.message, &limits) {
            Ok(p) => p,
            Err(e) => {
                let why = if reply.finish_reason.as_deref() == Some("length") {
                    format!("{} (the reply was cut off at max_tokens)", e.kind)
                } else {
                    e.kind.to_string()
                };
                step_trace.raw_reply = Some(e.raw);
                step_trace.reasoning = reply.message.reasoning_field().map(str::to_string);
                step_trace.reply_error = Some(e.kind);
                let (atoms, goal) = evaluate(episode.goal.as_ref(), &seen.world);
                step_trace.predicates = atoms;
                step_trace.goal = goal;
                goal_trace.extend(goal);
                // Recorded like any step (no action, the same frame), so a replay shows the garbled reply.
                let (bytes, format) = seen.log_bytes();
                let rec = recorded_step(&step_trace, None, images_per_request, &seen.world);
                Recorder::send(&mut recorder, &episode.id, |s| s.step(&rec, bytes, format));
                trace.push(step_trace);
                history.push(PastStep {
                    action: format!("(unusable reply: {why})"),
                    valid: false,
                    reason: Some(why.clone()),
                });
                reply_error = Some(why);
                steps += 1;
                consecutive_invalid += 1;
                if consecutive_invalid >= config.max_consecutive_invalid {
                    break;
                }
                continue;
            }
        };
        consecutive_invalid = 0;
        reply_error = None;
        step_trace.raw_reply = Some(crate::parse::raw_text(&reply.message));
        step_trace.reasoning = parsed.reasoning.clone();
        let actions: Vec<Action> =
            if config.plan_mode { parsed.actions } else { parsed.actions.into_iter().take(1).collect() };

        // Act.
        for (i, action) in actions.into_iter().enumerate() {
            if steps >= episode.max_steps {
                break 'episode;
            }
            let Some(e) = env.take() else { break 'episode };
            let act = action.clone();
            let outcome = on_env(e, move |e| {
                let step = e.step(&act).map_err(|x| x.to_string())?;
                observe(e, step.observation, step.valid, step.reason, image_format, log_frames)
            })
            .await;
            let next = match outcome {
                Some((e, Ok(next))) => {
                    env = Some(e);
                    next
                }
                Some((e, Err(msg))) => {
                    env = Some(e);
                    error = Some(msg);
                    break 'episode;
                }
                None => {
                    error = Some("the env panicked".into());
                    break 'episode;
                }
            };
            steps += 1;
            let mut t = if i == 0 {
                step_trace.clone()
            } else {
                StepTrace {
                    step: steps,
                    latency_ms: 0,
                    prompt_tokens: 0,
                    completion_tokens: 0,
                    attempts: 0,
                    ..step_trace.clone()
                }
            };
            t.action = Some(action.to_string());
            t.valid = next.valid;
            t.reason = next.reason.clone();
            let (atoms, goal) = evaluate(episode.goal.as_ref(), &next.world);
            t.predicates = atoms;
            t.goal = goal;
            t.frame_blake3 = next.frame_blake3.clone();
            goal_trace.extend(goal);
            let (bytes, format) = next.log_bytes();
            let rec = recorded_step(&t, Some(&action), if i == 0 { images_per_request } else { 0 }, &next.world);
            Recorder::send(&mut recorder, &episode.id, |s| s.step(&rec, bytes, format));
            trace.push(t);
            history.push(PastStep { action: action.to_string(), valid: next.valid, reason: next.reason.clone() });
            if config.prompt.history_frames > 0 {
                // The frame this action was taken on: the prompt's for the first action of a reply, a later one
                // for the rest of a plan.
                match (i, &seen.encoded) {
                    (0, _) => past_images.push(Arc::clone(&url)),
                    (_, Ok(e)) => past_images.push(Arc::new(e.data_url())),
                    (_, Err(_)) => {}
                }
                let excess = past_images.len().saturating_sub(config.prompt.history_frames);
                past_images.drain(..excess);
            }
            seen = next;
            if let Action::Report { status, answer } = action {
                report = Some(GivenReport { status, answer });
                break 'episode;
            }
        }
    }
    let record = finish(episode, trace, goal_trace, report, error, fatal);
    let r = &record.result;
    let summary = RecordingSummary {
        w: r.w,
        b: r.b,
        outcome: r.outcome.as_str().to_string(),
        score: r.score,
        error: r.error.clone(),
    };
    Recorder::send(&mut recorder, &episode.id, |s| s.finish(&summary));
    (env, record)
}

fn finish(
    episode: &Episode,
    trace: Vec<StepTrace>,
    goal_trace: Vec<bool>,
    report: Option<GivenReport>,
    error: Option<String>,
    fatal: Option<ModelError>,
) -> EpisodeRecord {
    let steps = trace.len() as u32;
    let invalid = trace.iter().filter(|t| !t.valid).count() as u32;
    let evidence = EpisodeEvidence {
        feasible: episode.feasible,
        expected: episode.expected_report.clone(),
        goal_trace,
        report: report.clone(),
        steps,
        oracle_steps: episode.oracle_steps,
        errored: error.is_some(),
    };
    let score = score_episode(&evidence);
    EpisodeRecord { result: EpisodeResult::new(episode, &score, steps, invalid, report, error), trace, fatal }
}

//! The closed loop for one episode: observe → the actor decides → act, until a report, `done`, the budget, or the
//! actor gives up. Every `praxis run` goes through it, a model's and a policy's alike (see [`crate::actor`]), in
//! every action interface alike: what a step is, what ends a plan or the episode and what progress counts are the
//! episode's [`Interface`]'s, asked at each point below, so this file holds no rule of any one interface.
//!
//! Simulator calls (reset, step, world state, frame encoding) run on the env threads ([`EnvCalls`]), so a slow
//! world never stalls model calls; everything else is async. The rules, one each:
//! - an unusable reply is an invalid action: recorded with the raw reply, counted, charged to the budget as the
//!   interface charges it, never replaced by a guessed action (the model actor tells the model why next turn);
//! - an env error, an actor error or a goal predicate that cannot be evaluated ends the episode as `errored`, with
//!   the error in its row; a fatal model error (no retry can fix it) is handed up so the runner stops the run;
//! - an env that returned an error is not handed back for reuse: the runner makes a fresh one for the next
//!   episode, so a crashed simulator process is replaced instead of erroring every episode after it;
//! - a report ends the episode, and so does a step that returns `done`; an empty plan ends it;
//! - after each action the interface says whether the plan goes on, the actor is asked again, or the episode
//!   ends ([`Interface::after_action`]).

use praxis_envs::{Action, Env, EnvError, Observation, Predicate, PredicateError, WorldState};
use praxis_episodes::Episode;
use praxis_episodes::record::{
    EpisodeHeader, ModelExchange, RecordedStep, RecordingSink, RecordingSummary, SkillStep, TurnTokens,
};
use praxis_frames::{EncodedFrame, FrameError, ImageFormat};
use serde::{Deserialize, Serialize};

use crate::actor::{ActorError, CallTrace, EpisodeActor, Executed, View};
use crate::client::ModelError;
use crate::env_threads::EnvCalls;
use crate::interface::{
    ActionOutcome, EndState, EpisodeJudge, Interface, JudgedStep, LastTurn, Next, Settled, StepDetail, Tally,
};
use crate::parse::ReplyErrorKind;
use crate::results::EpisodeResult;
use crate::score::{EpisodeEvidence, GivenReport, score_episode};
use crate::turn::GiveUp;

/// One step of the trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepTrace {
    /// 1-based step.
    pub step: u32,
    /// The turn's prompt text (images left out; empty for a policy).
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
    /// Model latency, milliseconds (0 for the later actions of a plan, and for policies).
    pub latency_ms: u64,
    /// Prompt tokens of the call.
    pub prompt_tokens: u64,
    /// Completion tokens of the call.
    pub completion_tokens: u64,
    /// HTTP attempts the call took (0: no model call).
    pub attempts: u32,
    /// The normalisations that made the reply readable, by name; absent when it was read strictly.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub normalised: Vec<String>,
    /// The server's own speeds for the call (llama-server's `timings`), when it reports them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds: Option<crate::client::ServerSpeeds>,
    /// A skill's name, feedback and low-level moves (the skill interface).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skill: Option<SkillStep>,
    /// The call as tokens (`--record-tokens`), on the step of its first action.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tokens: Option<Box<TurnTokens>>,
    /// The benchmark's judgement of the step, where its interface judges steps (VIGIL's `judge_result`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub judged: Option<serde_json::Value>,
    /// Requests of the turn after its first: its protocol's correction retries (absent when none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub corrections: u32,
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

impl StepTrace {
    /// The `i`th action's step of the turn traced in `self`, numbered `step`. The later actions of a plan keep the
    /// turn's prompt and reply; the call's figures count once (its tokens are taken, not copied, onto the first
    /// action's step).
    fn for_action(&mut self, i: usize, step: u32) -> StepTrace {
        if i == 0 {
            let tokens = self.tokens.take();
            StepTrace { tokens, ..self.clone() }
        } else {
            StepTrace {
                step,
                latency_ms: 0,
                prompt_tokens: 0,
                completion_tokens: 0,
                attempts: 0,
                speeds: None,
                corrections: 0,
                ..self.clone()
            }
        }
    }

    fn of_call(step: u32, call: CallTrace, frame_blake3: &str) -> Self {
        Self {
            step,
            prompt: call.prompt,
            raw_reply: call.raw_reply,
            reasoning: call.reasoning,
            finish_reason: call.finish_reason,
            action: None,
            reply_error: None,
            valid: false,
            reason: None,
            predicates: Vec::new(),
            goal: None,
            frame_blake3: frame_blake3.to_string(),
            latency_ms: call.latency_ms,
            prompt_tokens: call.prompt_tokens,
            completion_tokens: call.completion_tokens,
            attempts: call.attempts,
            normalised: call.normalised,
            speeds: call.speeds,
            skill: None,
            tokens: call.tokens,
            judged: None,
            corrections: call.corrections,
        }
    }
}

/// An episode the loop has finished (its recording, if any, is already closed).
#[derive(Debug, Clone)]
pub struct FinishedEpisode {
    /// The results row.
    pub result: EpisodeResult,
    /// Every step.
    pub trace: Vec<StepTrace>,
    /// A fatal model error: the run must stop.
    pub fatal: Option<ModelError>,
    /// The world at the end (`None` when the episode ended before its first observation was read).
    pub world: Option<WorldState>,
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

/// Where an episode is recorded, with what the header needs.
pub struct Recorder {
    /// The sink (an MCAP file, a Rerun file, both).
    pub sink: Box<dyn RecordingSink>,
    /// Pack name.
    pub pack: String,
    /// Pack SHA-256.
    pub pack_sha256: String,
    /// Frames for the log as the model saw them (`None`), or smaller.
    pub log_frames: Option<LogFrames>,
    /// What the backend was made with besides its name (`EnvFactory::made_with`), for the header.
    pub env_made_with: Option<serde_json::Value>,
}

impl Recorder {
    /// `mode`'s recorder of one episode, its files `dir/NAME.*` (`None`: nothing recorded, or the files could not
    /// be made, which is logged: the episode runs unrecorded).
    pub fn open(
        mode: praxis_episodes::record::RecordMode,
        dir: &std::path::Path,
        name: &str,
        (pack, pack_sha256): (&str, &str),
        log_frames: Option<LogFrames>,
    ) -> Option<Self> {
        match mode.open(dir, name) {
            Ok(sink) => sink.map(|sink| Recorder {
                sink,
                pack: pack.to_string(),
                pack_sha256: pack_sha256.to_string(),
                log_frames,
                env_made_with: None,
            }),
            Err(e) => {
                tracing::warn!(episode = name, "not recording: {e}");
                None
            }
        }
    }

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

/// Why an episode ended errored (the text goes into its row).
#[derive(Debug, thiserror::Error)]
enum LoopError {
    /// The env failed.
    #[error("{0}")]
    Env(#[from] EnvError),
    /// The env's reset panicked (the env is gone).
    #[error("the env panicked on reset")]
    PanickedOnReset,
    /// The env's step panicked (the env is gone).
    #[error("the env panicked")]
    Panicked,
    /// The frame the actor needs could not be encoded.
    #[error("encoding the frame: {0}")]
    Encode(FrameError),
    /// A goal atom names what the world does not have.
    #[error("the goal predicate cannot be evaluated: {0}")]
    Goal(#[from] PredicateError),
    /// The actor could not go on with this episode.
    #[error(transparent)]
    Actor(crate::turn::EpisodeFault),
    /// A model error no retry can fix (the run stops).
    #[error("{0}")]
    Fatal(ModelError),
}

/// Runs one episode of `actor` on `env`, its env calls made through `calls`; returns the env (for reuse) when it
/// survived. `frame_format` is the actor's [`crate::actor::Actor::frame_format`].
pub async fn run_episode<A: EpisodeActor>(
    actor: &mut A,
    frame_format: Option<ImageFormat>,
    calls: &EnvCalls,
    env: Box<dyn Env>,
    episode: &Episode,
    seed: u64,
    recorder: Option<Recorder>,
) -> (Option<Box<dyn Env>>, FinishedEpisode) {
    let interface = crate::interface::of_checked(&episode.interface);
    let frames = FrameUse {
        model: frame_format,
        log: recorder.as_ref().and_then(|r| r.log_frames),
        recording: recorder.is_some(),
    };
    let env = interface.env(env, episode);
    let mut p = match Playing::start(interface, frames, calls, env, episode, seed, recorder).await {
        Ok(p) => p,
        Err(ended) => return ended,
    };
    while p.tally.turn_left() {
        let step_no = p.tally.steps + 1;
        let Some(decision) = p.decide(actor, step_no).await else { break };
        let images = decision.call.images;
        p.run.planner_calls += 1;
        let mut turn_trace = StepTrace::of_call(step_no, decision.call, &p.seen.frame_blake3);
        if let Some(kind) = decision.unusable {
            // An unusable reply: an invalid action on the same frame, recorded like any other so a replay shows it.
            turn_trace.reply_error = Some(kind);
            if p.unusable(turn_trace, images, decision.give_up) == Flow::End {
                break;
            }
            continue;
        }
        if decision.actions.is_empty() {
            // An empty plan: the model ends the episode (recorded in the trace, so the reply is kept).
            turn_trace.valid = true;
            p.run.trace.push(turn_trace);
            break;
        }
        let mut flow = Flow::Next;
        for (i, action) in decision.actions.into_iter().enumerate() {
            flow = p.act(actor, i, action, &mut turn_trace, images).await;
            if flow != Flow::Next {
                break;
            }
        }
        if flow == Flow::End {
            break;
        }
        if let Some(why) = decision.give_up {
            // The actor asked for no further turn (its token cap): the episode ends as it stands.
            p.run.ended_by = Some(why);
            break;
        }
    }
    p.finish()
}

/// What follows an action or an unusable reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flow {
    /// The plan's next action, or the next turn.
    Next,
    /// The actor is asked again (the rest of the plan is dropped).
    Replan,
    /// The episode ends.
    End,
}

/// One episode in play: what [`run_episode`]'s steps share.
struct Playing<'a> {
    interface: &'static dyn Interface,
    frames: FrameUse,
    calls: &'a EnvCalls,
    episode: &'a Episode,
    recorder: Option<Recorder>,
    run: Progress,
    tally: Tally,
    /// The env, while it has not failed.
    env: Option<Box<dyn Env>>,
    /// What the last env call showed.
    seen: Seen,
    /// The episode's skill list, as the env numbers it.
    skill_names: Vec<String>,
    /// The benchmark's judge of the episode (the interface's).
    judge: Box<dyn EpisodeJudge>,
}

impl<'a> Playing<'a> {
    /// Resets the env, observes the start and writes the recording's header; an episode that cannot start is
    /// returned finished.
    async fn start(
        interface: &'static dyn Interface,
        frames: FrameUse,
        calls: &'a EnvCalls,
        env: Box<dyn Env>,
        episode: &'a Episode,
        seed: u64,
        mut recorder: Option<Recorder>,
    ) -> Result<Self, (Option<Box<dyn Env>>, FinishedEpisode)> {
        let mut run = Progress::default();
        let task = episode.task();
        let env_name = env.name().to_string();
        let first = calls
            .run(env, move |e| {
                let obs = e.reset(&task, seed).map_err(LoopError::from)?;
                // The episode's skill list, as the env numbers it (a house skill env from the scene, an
                // EmbodiedBench env its own): what the actor is shown and the trace names.
                let names = e.skill_names().unwrap_or_default();
                observe(e, obs, frames).map(|seen| (seen, names))
            })
            .await;
        let (env, seen, skill_names) = match first {
            Some((env, Ok((seen, names)))) => (Some(env), seen, names),
            Some((_, Err(e))) => return Err((None, run.fail(e).finish(interface, episode, None, None))),
            None => {
                return Err((None, run.fail(LoopError::PanickedOnReset).finish(interface, episode, None, None)));
            }
        };
        let (atoms0, goal0) = match evaluate(episode.goal.as_ref(), &seen.world) {
            Ok(v) => v,
            Err(e) => return Err((env, run.fail(e.into()).finish(interface, episode, None, None))),
        };
        run.goal_trace.extend(goal0);
        if let Some(r) = recorder.as_ref() {
            let header = EpisodeHeader {
                pack: r.pack.clone(),
                pack_sha256: r.pack_sha256.clone(),
                env: env_name,
                env_made_with: r.env_made_with.clone(),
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
        let tally = interface.budget(episode);
        let mut judge = interface.judge(episode);
        judge.start(&seen.world);
        Ok(Self { interface, frames, calls, episode, recorder, run, tally, env, seen, skill_names, judge })
    }

    /// Asks the actor for the turn's decision; `None` when the episode ends instead (the error in the row).
    async fn decide<A: EpisodeActor>(&mut self, actor: &mut A, step: u32) -> Option<crate::turn::Decision> {
        let frame = match (self.frames.model, &self.seen.encoded) {
            (None, _) | (_, None) => None,
            (Some(_), Some(Ok(f))) => Some(f),
            (Some(_), Some(Err(e))) => {
                self.run.error = Some(LoopError::Encode(e.clone()));
                return None;
            }
        };
        let view = View {
            episode: self.episode,
            step,
            frame,
            text: self.seen.text.as_deref(),
            frame_size: self.seen.frame_size,
            world: &self.seen.world,
            skills: &self.skill_names,
        };
        match actor.decide(&view).await {
            Ok(d) => Some(d),
            Err(ActorError::Episode(e)) => {
                self.run.error = Some(LoopError::Actor(e));
                None
            }
            Err(ActorError::Fatal(e)) => {
                self.run.error = Some(LoopError::Fatal(e));
                None
            }
        }
    }

    /// Records an unusable reply as an invalid action on the same frame and charges it as the interface does.
    fn unusable(&mut self, mut turn_trace: StepTrace, images: u32, give_up: Option<GiveUp>) -> Flow {
        let (atoms, goal) = match evaluate(self.episode.goal.as_ref(), &self.seen.world) {
            Ok(v) => v,
            Err(e) => {
                self.run.error = Some(e.into());
                return Flow::End;
            }
        };
        (turn_trace.predicates, turn_trace.goal) = (atoms, goal);
        self.run.goal_trace.extend(goal);
        let judged = JudgedStep { action: None, valid: false, reason: None, target: None, world: &self.seen.world };
        let verdict = self.judge.step(&judged);
        turn_trace.judged = verdict.record;
        let (bytes, format) = self.seen.log_bytes();
        let rec = recorded_step(&turn_trace, None, images, &self.seen.world);
        Recorder::send(&mut self.recorder, &self.episode.id, |s| s.step(&rec, bytes, format));
        self.run.trace.push(turn_trace);
        self.interface.charge_unusable(&mut self.tally);
        if let Some(why) = give_up {
            self.run.ended_by = Some(why);
            return Flow::End;
        }
        if verdict.closes { Flow::End } else { Flow::Next }
    }

    /// Runs the `i`th action of the turn's plan: the env's step, its trace and recording, the actor told, and what
    /// the interface says follows.
    async fn act<A: EpisodeActor>(
        &mut self,
        actor: &mut A,
        i: usize,
        action: Action,
        turn_trace: &mut StepTrace,
        images: u32,
    ) -> Flow {
        if !self.tally.step_left() {
            return Flow::End;
        }
        let Some(next) = self.step_env(&action).await else { return Flow::End };
        self.tally.steps += 1;
        let mut t = turn_trace.for_action(i, self.tally.steps);
        t.action = Some(action.to_string());
        t.valid = next.valid;
        t.reason = next.reason.clone();
        let detail = StepDetail {
            valid: next.valid,
            reason: next.reason.as_deref(),
            feedback: next.feedback.as_deref(),
            moves: &next.moves,
        };
        t.skill = self.interface.skill_step(&action, &self.skill_names, &detail);
        t.frame_blake3 = next.frame_blake3.clone();
        let evaluated = evaluate(self.episode.goal.as_ref(), &next.world);
        if let Ok((atoms, goal)) = &evaluated {
            (t.predicates, t.goal) = (atoms.clone(), *goal);
            self.run.goal_trace.extend(*goal);
            self.run.latch(self.episode.goal.as_ref(), &next.world);
        }
        let judged = JudgedStep {
            action: Some(&action),
            valid: next.valid,
            reason: next.reason.as_deref(),
            target: next.target.as_deref(),
            world: &next.world,
        };
        let verdict = self.judge.step(&judged);
        t.judged = verdict.record;
        let (bytes, format) = next.log_bytes();
        let rec = recorded_step(&t, Some(&action), if i == 0 { images } else { 0 }, &next.world);
        Recorder::send(&mut self.recorder, &self.episode.id, |s| s.step(&rec, bytes, format));
        let shown_feedback = t.skill.as_ref().map(|s| s.feedback.clone());
        self.run.trace.push(t);
        if let Err(e) = evaluated {
            self.run.error = Some(e.into());
            return Flow::End;
        }
        actor.executed(&Executed {
            action: &action,
            valid: next.valid,
            reason: next.reason.as_deref(),
            feedback: shown_feedback.as_deref(),
            acted_on: self.seen.encoded.as_ref().and_then(|r| r.as_ref().ok()),
        });
        let outcome =
            ActionOutcome { valid: next.valid, done: next.done, goal_met: self.run.goal_trace.last() == Some(&true) };
        self.seen = next;
        if let Action::Report { status, answer } = action {
            self.run.report = Some(GivenReport { status, answer });
            return Flow::End;
        }
        if verdict.closes {
            return Flow::End;
        }
        match self.interface.after_action(outcome, &mut self.tally) {
            Next::Continue => Flow::Next,
            Next::Replan => Flow::Replan,
            Next::End => Flow::End,
        }
    }

    /// Steps the env and observes the result; `None` when the env failed or panicked (the error in the row, the
    /// env dropped, not reused).
    async fn step_env(&mut self, action: &Action) -> Option<Seen> {
        let e = self.env.take()?;
        let (act, frames) = (action.clone(), self.frames);
        let outcome = self
            .calls
            .run(e, move |e| {
                let step = e.step(&act)?;
                let mut seen = observe(e, step.observation, frames)?;
                (seen.valid, seen.done, seen.reason) = (step.valid, step.done, step.reason);
                (seen.moves, seen.feedback, seen.target) = (step.moves, step.feedback, step.target);
                Ok::<_, LoopError>(seen)
            })
            .await;
        match outcome {
            Some((e, Ok(next))) => {
                self.env = Some(e);
                Some(next)
            }
            Some((_, Err(error))) => {
                self.run.error = Some(error);
                None
            }
            None => {
                self.run.error = Some(LoopError::Panicked);
                None
            }
        }
    }

    /// The row and trace, the recording closed, and the env if it survived.
    fn finish(mut self) -> (Option<Box<dyn Env>>, FinishedEpisode) {
        let settled = self.judge.settle();
        let mut finished = self.run.finish(self.interface, self.episode, Some(&self.seen.world), settled);
        finished.world = Some(self.seen.world);
        let r = &finished.result;
        let summary = RecordingSummary {
            w: r.w,
            b: r.b,
            outcome: r.outcome.as_str().to_string(),
            spl_b: r.spl_b,
            error: r.error.clone(),
        };
        Recorder::send(&mut self.recorder, &self.episode.id, |s| s.finish(&summary));
        (self.env, finished)
    }
}

/// What the loop has gathered so far.
#[derive(Default)]
struct Progress {
    trace: Vec<StepTrace>,
    goal_trace: Vec<bool>,
    report: Option<GivenReport>,
    error: Option<LoopError>,
    /// Turns the actor was asked (model calls, or a policy's decisions).
    planner_calls: u32,
    /// Why the actor asked for no further turn, if it did.
    ended_by: Option<GiveUp>,
    /// Each part of the goal's top-level `all`: whether it has held after some step.
    latched: Vec<bool>,
}

impl Progress {
    /// Marks the goal's parts that hold in `world` as reached.
    fn latch(&mut self, goal: Option<&Predicate>, world: &WorldState) {
        let Some(parts) = goal.map(Predicate::conjuncts) else { return };
        self.latched.resize(parts.len(), false);
        for (met, part) in self.latched.iter_mut().zip(parts) {
            *met |= part.eval(world).unwrap_or(false);
        }
    }

    fn fail(mut self, error: LoopError) -> Self {
        self.error = Some(error);
        self
    }

    /// The row, from the trace as the interface counts it; `world` is the world at the end (`None`: the episode
    /// never started, so it has no figures besides its error), `settled` the benchmark's settlement where its
    /// judge settles episodes (an errored episode is not settled: praxis counts it errored).
    fn finish(
        self,
        interface: &dyn Interface,
        episode: &Episode,
        world: Option<&WorldState>,
        settled: Option<Settled>,
    ) -> FinishedEpisode {
        // An empty plan's turn is in the trace (its reply is kept) but is no step.
        let steps = self
            .trace
            .iter()
            .filter(|t| t.action.is_some() || (t.reply_error.is_some() && interface.unusable_is_step()))
            .count() as u32;
        let invalid = self.trace.iter().filter(|t| !t.valid).count() as u32;
        let errored = self.error.is_some();
        let evidence =
            EpisodeEvidence::new(episode, interface.measures(), self.goal_trace, self.report.clone(), steps, errored);
        let settled = settled.filter(|_| !errored);
        let score = settled.as_ref().map_or_else(|| score_episode(&evidence), |s| s.score.clone());
        let (fatal, error) = match self.error {
            Some(LoopError::Fatal(e)) => {
                let text = e.to_string();
                (Some(e), Some(text))
            }
            other => (None, other.map(|e| e.to_string())),
        };
        let mut result = EpisodeResult::new(episode, &score, steps, invalid, self.report, error);
        let end = EndState {
            world,
            latched: &self.latched,
            planner_calls: self.planner_calls,
            last_turn: last_turn(&self.trace),
        };
        let extras = interface.extras(episode, &end);
        (result.progress, result.planner_calls) = (extras.progress, extras.planner_calls);
        result.settlement = settled.map(|s| s.record);
        // Only the spend guard is written: the rows of episodes that ended otherwise keep their bytes.
        result.ended_by = (self.ended_by == Some(GiveUp::TokenCap)).then(|| "max_episode_tokens".to_string());
        FinishedEpisode { result, trace: self.trace, fatal, world: None }
    }
}

/// Which encodings of each frame the episode needs.
#[derive(Debug, Clone, Copy)]
struct FrameUse {
    /// The actor's format (`None`: the actor looks at no frame).
    model: Option<ImageFormat>,
    /// The recording's smaller copy, when it keeps one.
    log: Option<LogFrames>,
    /// Whether the episode is recorded.
    recording: bool,
}

/// What the loop needs after each env call, computed on the env threads. The frame itself is not kept: once
/// encoded and hashed it is dropped there, so a rendering env can reuse its buffer for the next frame.
struct Seen {
    /// Width and height of the frame.
    frame_size: [u32; 2],
    /// The world's text description.
    text: Option<String>,
    /// The frame encoded for the model, or for a recording that keeps frames as they are (`None`: neither needs
    /// it), or why it could not be encoded.
    encoded: Option<Result<EncodedFrame, FrameError>>,
    /// The frame encoded for the log, when it is kept differently from the model's copy.
    logged: Option<Result<EncodedFrame, FrameError>>,
    /// BLAKE3 of the frame.
    frame_blake3: String,
    world: WorldState,
    /// The world accepted the action (true after a reset).
    valid: bool,
    /// The world's reason when it did not.
    reason: Option<String>,
    /// The world ended the episode.
    done: bool,
    /// A skill's low-level moves.
    moves: Vec<(Action, bool)>,
    /// The backend's own feedback for a skill.
    feedback: Option<String>,
    /// The object an `interact_pixel` resolved to.
    target: Option<String>,
}

/// Encodes and hashes `obs`'s frame as `frames` asks, and reads the world state; the step's own fields start as a
/// reset's (valid, not done).
fn observe(e: &mut dyn Env, obs: Observation, frames: FrameUse) -> Result<Seen, LoopError> {
    let as_sent = frames.model.or((frames.recording && frames.log.is_none()).then_some(ImageFormat::Jpeg));
    let encoded = as_sent.map(|format| praxis_frames::encode_frame(&obs.frame, format));
    let logged = frames
        .log
        .filter(|_| frames.recording)
        .map(|l| praxis_frames::encode_log_frame(&obs.frame, l.scale, l.jpeg_quality));
    let frame_blake3 = obs.frame.blake3_hex();
    let world = e.world_state()?;
    let frame_size = [obs.frame.width, obs.frame.height];
    Ok(Seen {
        frame_size,
        text: obs.text,
        encoded,
        logged,
        frame_blake3,
        world,
        valid: true,
        reason: None,
        done: false,
        moves: Vec::new(),
        feedback: None,
        target: None,
    })
}

impl Seen {
    /// The frame as the log keeps it: the model's bytes, or the smaller copy `LogFrames` asks for.
    fn log_bytes(&self) -> (&[u8], &'static str) {
        let pick = self.logged.as_ref().or(self.encoded.as_ref());
        pick.and_then(|p| p.as_ref().ok()).map_or((&[][..], "jpeg"), |e| (e.bytes.as_slice(), e.format()))
    }
}

/// Each goal atom by its text form with its value, and the goal's value (`None` without a goal).
type Evaluated = (Vec<(String, bool)>, Option<bool>);

/// Each goal atom and the goal itself in `world`; an atom that cannot be evaluated (an object the world does not
/// have) is the episode's error.
fn evaluate(goal: Option<&Predicate>, world: &WorldState) -> Result<Evaluated, PredicateError> {
    let Some(goal) = goal else { return Ok((Vec::new(), None)) };
    let atoms =
        goal.atoms().into_iter().map(|a| a.eval(world).map(|v| (a.to_string(), v))).collect::<Result<Vec<_>, _>>()?;
    Ok((atoms, Some(goal.eval(world)?)))
}

/// What an episode's last turn was, from its trace: a turn with an action acted, one with a reply error was
/// unusable, any other (no action, no error) was an empty plan.
pub fn last_turn(trace: &[StepTrace]) -> LastTurn {
    match trace.last() {
        None => LastTurn::None,
        Some(t) if t.action.is_some() => LastTurn::Acted,
        Some(t) if t.reply_error.is_some() => LastTurn::Unusable,
        Some(_) => LastTurn::EmptyPlan,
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
            tokens: t.tokens.clone(),
        }),
        skill: t.skill.clone(),
        judged: t.judged.clone(),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
#[path = "episode_loop_tests.rs"]
mod tests;

//! A model as the actor: each turn builds the prompt, asks the server, parses the reply.
//!
//! An unparseable reply is never replaced by a guessed action: it becomes a [`Decision`] with no action and the
//! reason, the model is told why on its next turn, and after `max_consecutive_invalid` of them in a row the actor
//! gives up on the episode.

use std::sync::Arc;

use praxis_envs::{Action, ActionLimits};
use praxis_episodes::Episode;
use praxis_frames::{EncodedFrame, ImageFormat};
use serde::{Deserialize, Serialize};

use super::{Actor, ActorError, ActorManifest, CallTrace, Decision, EpisodeActor, View};
use crate::client::{ChatRequest, ModelClient, ModelError, Part, Sampling};
use crate::parse::parse_plan;
use crate::parse::{ParseRules, ReplyErrorKind, parse_reply_with};
use crate::prompt::{ObservationMode, PastStep, PromptConfig, Turn, build_messages};
use crate::skill_prompt::{SkillTurn, plan_format, skill_messages, skill_turn_text};
use praxis_episodes::Interface;

/// How a model is asked and its replies are used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelSettings {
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
    /// Read only the strict reply forms: no normalisation (see [`crate::parse::Normalisation`]).
    pub strict_replies: bool,
    /// Constrain each reply to one well-formed call by sending its JSON schema as `response_format` (the server
    /// decodes under a grammar); calls are then read from the reply text, so the tool schema is not sent.
    pub response_schema: bool,
    /// For the skill interface: send the plan's JSON schema as `response_format` (EmbodiedBench does this for
    /// served models); off, the plan is read from free text (`--no-plan-schema`).
    pub plan_schema: bool,
}

impl Default for ModelSettings {
    fn default() -> Self {
        Self {
            prompt: PromptConfig::default(),
            sampling: Sampling::default(),
            tools: true,
            plan_mode: false,
            max_consecutive_invalid: 10,
            strict_replies: false,
            response_schema: false,
            plan_schema: true,
        }
    }
}

impl ModelSettings {
    /// An upper estimate of the context one request of an episode can need, tokens: its longest prompt
    /// ([`crate::prompt::prompt_tokens_estimate`]), the tool schema as the server's template writes it into the
    /// prompt, and `max_tokens` for the reply. Images are not counted.
    pub fn request_tokens_estimate(&self, instruction: &str, max_steps: u32) -> u64 {
        let prompt = crate::prompt::prompt_tokens_estimate(&self.prompt, instruction, max_steps);
        // The schema's size is the same for every episode: measured once.
        static TOOL_TOKENS: std::sync::LazyLock<u64> =
            std::sync::LazyLock::new(|| crate::client::tool_schema().to_string().len().div_ceil(3) as u64);
        let tools = if self.tools { *TOOL_TOKENS } else { 0 };
        prompt + tools + u64::from(self.sampling.max_tokens)
    }
}

/// The most of one reply's text (or reasoning) a step's trace and recording keep, bytes.
pub const KEPT_REPLY_BYTES: usize = 256 << 10;

/// `text` as the trace keeps it: whole up to [`KEPT_REPLY_BYTES`], else its start and a note of its length. A
/// trace is held until its episode ends, and 64 episodes of 40 steps of 4 MiB replies would be 10 GB.
fn kept(mut text: String) -> String {
    if text.len() > KEPT_REPLY_BYTES {
        let total = text.len();
        let mut cut = KEPT_REPLY_BYTES;
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        text.truncate(cut);
        text.push_str(&format!("\n[praxis kept the first {cut} of {total} bytes of this reply]"));
    }
    text
}

/// A model behind `C`, with its settings and the identity the manifest records.
pub struct ModelActor<C> {
    client: Arc<C>,
    settings: Arc<ModelSettings>,
    manifest: ActorManifest,
}

impl<C: ModelClient> ModelActor<C> {
    /// The actor for `client`, asked with `settings`; `manifest` names the model (see [`ActorManifest::model`]).
    pub fn new(client: Arc<C>, settings: ModelSettings, manifest: ActorManifest) -> Self {
        Self { client, settings: Arc::new(settings), manifest }
    }

    /// The client, shared.
    pub fn client(&self) -> &Arc<C> {
        &self.client
    }
}

impl<C: ModelClient> Actor for ModelActor<C> {
    type Episode = ModelEpisode<C>;

    fn start(&self, episode: &Episode, seed: u64) -> ModelEpisode<C> {
        ModelEpisode {
            client: Arc::clone(&self.client),
            settings: Arc::clone(&self.settings),
            seed,
            episode_id: episode.id.clone(),
            limits: ActionLimits { max_navigate_steps: self.settings.prompt.max_steps_per_move },
            history: Vec::new(),
            past_images: Vec::new(),
            turn_image: None,
            reply_error: None,
            unusable_in_a_row: 0,
            // The list is the env's, known after its reset: the first turn fills it in.
            skills: (episode.interface == Interface::Skills).then(|| SkillState {
                format: plan_format(0),
                names: Vec::new(),
                history: Vec::new(),
            }),
        }
    }

    fn frame_format(&self) -> Option<ImageFormat> {
        // Text-only prompts still encode the frame: it is what the recording shows of the step.
        Some(self.settings.prompt.image_format)
    }

    fn manifest(&self) -> ActorManifest {
        self.manifest.clone()
    }

    async fn check(&self) -> Result<(), ModelError> {
        self.client.check().await
    }
}

impl<C> ModelEpisode<C> {
    /// A reply that gives no action: the model is told why on its next turn, and the episode gives up after
    /// `max_consecutive_invalid` in a row.
    fn unusable(&mut self, call: CallTrace, kind: ReplyErrorKind, cut_off: bool) -> Decision {
        let why = if cut_off { format!("{kind} (the reply was cut off at max_tokens)") } else { kind.to_string() };
        self.history.push(PastStep {
            action: format!("(unusable reply: {why})"),
            valid: false,
            reason: Some(why.clone()),
        });
        self.reply_error = Some(why);
        self.unusable_in_a_row += 1;
        let give_up = self.unusable_in_a_row >= self.settings.max_consecutive_invalid;
        Decision { actions: Vec::new(), call, unusable: Some(kind), give_up }
    }
}

/// One episode's conversation state.
pub struct ModelEpisode<C> {
    client: Arc<C>,
    settings: Arc<ModelSettings>,
    seed: u64,
    episode_id: String,
    limits: ActionLimits,
    history: Vec<PastStep>,
    /// Data URLs of the frames the last `history_frames` actions were taken on, oldest first (each encoded once).
    past_images: Vec<Arc<String>>,
    /// This turn's frame URL until its first action is executed (then it joins `past_images`).
    turn_image: Option<Arc<String>>,
    /// Why the previous reply could not be used.
    reply_error: Option<String>,
    unusable_in_a_row: u32,
    /// The skill interface's state (`None` for function calls).
    skills: Option<SkillState>,
}

/// A skill episode's list and history.
struct SkillState {
    /// The numbered list the model is shown.
    names: Vec<String>,
    /// The plan schema as `response_format`.
    format: Arc<serde_json::Value>,
    /// Skills run so far with their feedback.
    history: Vec<SkillTurn>,
}

/// What asking the server gave: a reply to parse, or an unusable reply already turned into a decision.
enum Asked {
    Reply(crate::client::ModelReply, CallTrace),
    Unusable(Decision),
}

impl<C: ModelClient> ModelEpisode<C> {
    /// Sends `request`; a refusal no retry can fix is fatal, a reply the server could not read is unusable, any
    /// other failure ends the episode.
    async fn ask(&mut self, request: &ChatRequest, prompt: String, images: u32) -> Result<Asked, ActorError> {
        let reply = match self.client.complete(request).await {
            Ok(r) => r,
            Err(e @ ModelError::Fatal { .. }) => return Err(ActorError::Fatal(e)),
            Err(ModelError::UnreadReply(message)) => {
                // The model did reply; the server could not parse it: an unusable reply, not a server failure.
                let call = CallTrace { prompt, images, ..CallTrace::default() };
                return Ok(Asked::Unusable(self.unusable(call, ReplyErrorKind::UnreadByServer { message }, false)));
            }
            Err(e) => return Err(ActorError::Episode(e.to_string())),
        };
        let call = CallTrace {
            prompt,
            raw_reply: None,
            reasoning: None,
            finish_reason: reply.finish_reason.clone(),
            latency_ms: reply.latency_ms,
            prompt_tokens: reply.usage.prompt_tokens,
            completion_tokens: reply.usage.completion_tokens,
            attempts: reply.attempts,
            images,
            normalised: Vec::new(),
            speeds: reply.speeds,
        };
        Ok(Asked::Reply(reply, call))
    }

    /// A turn of the skill interface: the skill prompt (one user message), a plan back.
    async fn decide_skills(&mut self, view: &View<'_>) -> Result<Decision, ActorError> {
        let settings = Arc::clone(&self.settings);
        let Some(state) = self.skills.as_mut() else { return Err(ActorError::Episode("no skill list".into())) };
        // The env's list, fixed from its reset for the whole episode: taken on the first turn.
        if state.names.is_empty() && !view.skills.is_empty() {
            state.names = view.skills.to_vec();
            state.format = plan_format(state.names.len());
        }
        let state = &*state;
        let Some(frame) = view.frame else {
            return Err(ActorError::Episode("no frame was encoded for the model".into()));
        };
        let episode = view.episode;
        let mut text =
            skill_turn_text(episode.skill_set, &state.names, &episode.instruction, &state.history, episode.max_steps);
        let observation = settings.prompt.observation;
        if observation == ObservationMode::Text {
            text = text.replacen("(the image above)", "(described in words below)", 1);
        }
        if observation != ObservationMode::Image
            && let Some(seen) = view.text
        {
            text.push_str(&format!("\n\nWhat the robot sees, in words: {seen}"));
        }
        if let Some(why) = &self.reply_error {
            text.push_str(&format!("\n\nYour last reply could not be used: {why}. Reply with the JSON object only."));
        }
        // The current frame, after the frames the last `history_frames` skills were run on (none by default, as
        // EmbodiedBench shows one frame).
        let mut frames = Vec::new();
        if observation != ObservationMode::Text {
            let url = Arc::new(frame.data_url());
            frames.extend(self.past_images.iter().cloned());
            frames.push(Arc::clone(&url));
            self.turn_image = Some(url);
        }
        let images = frames.len() as u32;
        let request = ChatRequest {
            messages: skill_messages(frames, text.clone()),
            tools: false,
            response_schema: false,
            plan_format: settings.plan_schema.then(|| Arc::clone(&state.format)),
            sampling: settings.sampling.clone(),
            seed: self.seed.wrapping_add(u64::from(view.step)),
            episode_id: self.episode_id.clone(),
            step: view.step,
        };
        let (reply, mut call) = match self.ask(&request, text, images).await? {
            Asked::Reply(reply, call) => (reply, call),
            Asked::Unusable(decision) => return Ok(decision),
        };
        let names = self.skills.as_ref().map(|s| s.names.as_slice()).unwrap_or_default();
        match parse_plan(&reply.message, names, ParseRules { strict: settings.strict_replies }) {
            Ok(plan) => {
                call.normalised = plan.normalised.iter().map(|n| n.as_str().to_string()).collect();
                call.raw_reply = Some(kept(crate::parse::raw_text(&reply.message)));
                call.reasoning = plan.thinking.or(plan.reflection).map(kept);
                self.unusable_in_a_row = 0;
                self.reply_error = None;
                let actions = plan.steps.iter().map(|s| Action::Skill { id: s.action_id as u32 }).collect();
                Ok(Decision { actions, call, unusable: None, give_up: false })
            }
            Err(e) => {
                call.raw_reply = Some(kept(e.raw));
                call.reasoning = reply.message.reasoning_field().map(|r| kept(r.to_string()));
                let cut_off = reply.finish_reason.as_deref() == Some("length");
                Ok(self.unusable(call, ReplyErrorKind::BadPlan { plan: e.kind }, cut_off))
            }
        }
    }
}

impl<C: ModelClient> EpisodeActor for ModelEpisode<C> {
    async fn decide(&mut self, view: &View<'_>) -> Result<Decision, ActorError> {
        if self.skills.is_some() {
            return self.decide_skills(view).await;
        }
        let settings = Arc::clone(&self.settings);
        let Some(frame) = view.frame else {
            return Err(ActorError::Episode("no frame was encoded for the model".into()));
        };
        let url = Arc::new(frame.data_url());
        self.past_images.push(Arc::clone(&url));
        let turn = Turn {
            instruction: &view.episode.instruction,
            step: view.step,
            max_steps: view.episode.max_steps,
            history: &self.history,
            images: &self.past_images,
            observation_text: view.text,
            reply_error: self.reply_error.as_deref(),
        };
        let (messages, prompt) = build_messages(&settings.prompt, &turn);
        let images = messages.iter().flat_map(|m| &m.parts).filter(|p| matches!(p, Part::ImageUrl(_))).count() as u32;
        self.past_images.pop(); // the current frame joins the history only when an action is taken on it
        self.turn_image = Some(url);
        let request = ChatRequest {
            messages,
            tools: settings.tools,
            response_schema: settings.response_schema,
            plan_format: None,
            sampling: settings.sampling.clone(),
            seed: self.seed.wrapping_add(u64::from(view.step)),
            episode_id: self.episode_id.clone(),
            step: view.step,
        };
        let (reply, mut call) = match self.ask(&request, prompt, images).await? {
            Asked::Reply(reply, call) => (reply, call),
            Asked::Unusable(decision) => return Ok(decision),
        };
        let rules = ParseRules { strict: settings.strict_replies };
        match parse_reply_with(&reply.message, &self.limits, rules) {
            Ok(parsed) => {
                call.normalised = parsed.normalised.iter().map(|n| n.as_str().to_string()).collect();
                self.unusable_in_a_row = 0;
                self.reply_error = None;
                call.raw_reply = Some(kept(crate::parse::raw_text(&reply.message)));
                call.reasoning = parsed.reasoning.map(kept);
                let mut actions = parsed.actions;
                if !settings.plan_mode {
                    actions.truncate(1);
                }
                Ok(Decision { actions, call, unusable: None, give_up: false })
            }
            Err(e) => {
                call.raw_reply = Some(kept(e.raw));
                call.reasoning = reply.message.reasoning_field().map(|r| kept(r.to_string()));
                Ok(self.unusable(call, e.kind, reply.finish_reason.as_deref() == Some("length")))
            }
        }
    }

    fn executed(
        &mut self,
        action: &Action,
        valid: bool,
        reason: Option<&str>,
        feedback: Option<&str>,
        acted_on: Option<&EncodedFrame>,
    ) {
        if let (Some(state), Action::Skill { id }) = (self.skills.as_mut(), action) {
            let name = state.names.get(*id as usize).cloned().unwrap_or_default();
            // The loop words every skill's feedback once (the backend's own, or praxis's).
            let feedback = feedback.unwrap_or_default().to_string();
            state.history.push(SkillTurn { action_id: *id as usize, name, feedback });
        } else {
            self.history.push(PastStep { action: action.to_string(), valid, reason: reason.map(str::to_string) });
        }
        let keep = self.settings.prompt.history_frames;
        let turn_image = self.turn_image.take();
        if keep == 0 || self.settings.prompt.observation == ObservationMode::Text {
            return;
        }
        // The frame this action was taken on: the prompt's for the first action of a reply, a later one for the
        // rest of a plan.
        match (turn_image, acted_on) {
            (Some(url), _) => self.past_images.push(url),
            (None, Some(frame)) => self.past_images.push(Arc::new(frame.data_url())),
            (None, None) => {}
        }
        let excess = self.past_images.len().saturating_sub(keep);
        self.past_images.drain(..excess);
    }
}

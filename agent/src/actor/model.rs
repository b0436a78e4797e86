//! A model as the actor: each turn the episode's interface builds the request, the server is asked, and the
//! interface reads the reply.
//!
//! An unparseable reply is never replaced by a guessed action: it becomes a [`Decision`] with no action and the
//! reason, the model is told why on its next turn, and after `max_consecutive_invalid` of them in a row the actor
//! gives up on the episode.

use std::sync::Arc;

use praxis_episodes::Episode;
use praxis_frames::ImageFormat;

use super::{Actor, ActorError, ActorManifest, CallTrace, Decision, EpisodeActor, Executed, View};
use crate::client::{ChatRequest, ModelClient, ModelError};
use crate::interface::{ImageHistory, ModelTurns, TurnContext};
use crate::model_settings::ModelSettings;
use crate::parse::{ParseRules, ReplyErrorKind};
use crate::prompt::ObservationMode;
use crate::turn::GiveUp;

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
            turns: crate::interface::of_checked(&episode.interface).model_turns(episode, &self.settings),
            settings: Arc::clone(&self.settings),
            seed,
            episode_id: episode.id.clone(),
            images: ImageHistory::default(),
            reply_error: None,
            unusable_in_a_row: 0,
            tokens_used: 0,
            previous_ids: None,
            hashes: super::turn_tokens::ImageHashes::default(),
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

/// A model call that failed: a refusal no retry can fix stops the run, any other failure ends the episode.
fn failed_call(e: ModelError) -> ActorError {
    match e {
        ModelError::Fatal { .. } | ModelError::NoTokens(_) => ActorError::Fatal(e),
        e => ActorError::Episode(crate::turn::EpisodeFault::Model(e)),
    }
}

/// What a turn's earlier requests cost, where its protocol asked again.
#[derive(Debug, Default)]
struct Spent {
    latency_ms: u64,
    prompt_tokens: u64,
    completion_tokens: u64,
    attempts: u32,
}

impl Spent {
    fn add(&mut self, reply: &crate::client::ModelReply) {
        self.latency_ms += reply.latency_ms;
        self.prompt_tokens += reply.usage.prompt_tokens;
        self.completion_tokens += reply.usage.completion_tokens;
        self.attempts += reply.attempts;
    }
}

/// One episode's conversation state.
pub struct ModelEpisode<C> {
    client: Arc<C>,
    /// The interface's side of the conversation: requests, reading replies, the history it shows.
    turns: Box<dyn ModelTurns>,
    settings: Arc<ModelSettings>,
    seed: u64,
    episode_id: String,
    images: ImageHistory,
    /// Why the previous reply could not be used.
    reply_error: Option<String>,
    unusable_in_a_row: u32,
    /// Prompt and completion tokens of the episode's calls so far, as the server counted them.
    tokens_used: u64,
    /// With `--record-tokens`: the previous turn's prompt then completion ids, which a turn that extends it should
    /// begin with, and how many messages it sent.
    previous_ids: Option<(Vec<u32>, usize)>,
    /// With `--record-tokens`: the hashes of the images sent so far.
    hashes: super::turn_tokens::ImageHashes,
}

impl<C> ModelEpisode<C> {
    /// A reply that gives no action: the model is told why on its next turn, and the episode gives up after
    /// `max_consecutive_invalid` in a row.
    fn unusable(&mut self, call: CallTrace, kind: ReplyErrorKind, cut_off: bool) -> Decision {
        let why = if cut_off { format!("{kind} (the reply was cut off at max_tokens)") } else { kind.to_string() };
        self.turns.unusable(&why);
        self.reply_error = Some(why);
        self.unusable_in_a_row += 1;
        let give_up =
            (self.unusable_in_a_row >= self.settings.max_consecutive_invalid).then_some(GiveUp::UnusableReplies);
        Decision { actions: Vec::new(), call, unusable: Some(kind), give_up }
    }
}

impl<C: ModelClient> EpisodeActor for ModelEpisode<C> {
    async fn decide(&mut self, view: &View<'_>) -> Result<Decision, ActorError> {
        let Some(frame) = view.frame else {
            return Err(ActorError::Episode(crate::turn::EpisodeFault::NoFrame));
        };
        let ctx = TurnContext { images: &mut self.images, reply_error: self.reply_error.as_deref() };
        let turn = self.turns.request(view, frame, ctx)?;
        let request = ChatRequest {
            messages: turn.messages,
            tools: turn.tools,
            response_schema: turn.response_schema,
            plan_format: turn.response_format,
            sampling: self.settings.sampling.clone(),
            seed: self.seed.wrapping_add(u64::from(view.step)),
            episode_id: self.episode_id.clone(),
            step: view.step,
            record_tokens: self.settings.record_tokens,
        };
        let (prompt, images, extends_previous) = (turn.prompt, turn.images, turn.extends_previous);
        // A refusal no retry can fix is fatal, a reply the server could not read is unusable, any other failure
        // ends the episode.
        let mut reply = match self.client.complete(&request).await {
            Ok(r) => r,
            Err(ModelError::UnreadReply(message)) => {
                // The model did reply; the server could not parse it: an unusable reply, not a server failure. Its
                // tokens are not known, so the next turn has nothing to extend.
                self.previous_ids = None;
                let call = CallTrace { prompt, images, ..CallTrace::default() };
                return Ok(self.unusable(call, ReplyErrorKind::UnreadByServer { message }, false));
            }
            Err(e) => return Err(failed_call(e)),
        };
        self.tokens_used += reply.usage.prompt_tokens + reply.usage.completion_tokens;
        // The protocol's correction retries: the turn's request again with the interface's messages after it; the
        // figures add up, and the last reply is the turn's.
        let (mut corrections, mut spent) = (0u32, Spent::default());
        let mut request = request;
        let first_messages = request.messages.len();
        while let Some(extra) = self.turns.correction(&reply.message) {
            spent.add(&reply);
            request.messages.truncate(first_messages);
            request.messages.extend(extra);
            reply = self.client.complete(&request).await.map_err(failed_call)?;
            self.tokens_used += reply.usage.prompt_tokens + reply.usage.completion_tokens;
            corrections += 1;
        }
        let tokens = reply.tokens.take().map(|t| {
            let mut ids = t.prompt_ids.clone();
            ids.extend_from_slice(&t.completion_ids);
            let previous = self
                .previous_ids
                .as_ref()
                .map(|(ids, messages)| super::turn_tokens::Previous { ids, messages: *messages });
            let record =
                super::turn_tokens::turn_tokens(&request.messages, t, extends_previous, previous, &mut self.hashes);
            self.previous_ids = Some((ids, request.messages.len()));
            Box::new(record)
        });
        let mut call = CallTrace {
            prompt,
            raw_reply: None,
            reasoning: None,
            finish_reason: reply.finish_reason.clone(),
            latency_ms: reply.latency_ms + spent.latency_ms,
            prompt_tokens: reply.usage.prompt_tokens + spent.prompt_tokens,
            completion_tokens: reply.usage.completion_tokens + spent.completion_tokens,
            attempts: reply.attempts + spent.attempts,
            images,
            normalised: Vec::new(),
            speeds: reply.speeds,
            tokens,
            corrections,
        };
        let capped = self.settings.max_episode_tokens.is_some_and(|cap| self.tokens_used >= cap);
        let mut decision = match self.turns.read(&reply.message, ParseRules { strict: self.settings.strict_replies }) {
            Ok(read) => {
                call.normalised = read.normalised;
                call.raw_reply = Some(kept(crate::parse::raw_text(&reply.message)));
                call.reasoning = read.reasoning.map(kept);
                self.unusable_in_a_row = 0;
                self.reply_error = None;
                Decision { actions: read.actions, call, unusable: None, give_up: None }
            }
            Err(unread) => {
                call.raw_reply = Some(kept(unread.raw));
                call.reasoning = reply.message.reasoning_field().map(|r| kept(r.to_string()));
                let cut_off = reply.finish_reason.as_deref() == Some("length");
                self.unusable(call, unread.kind, cut_off)
            }
        };
        if capped {
            // A spend guard: this turn's actions still run (its tokens are spent), then the episode ends.
            decision.give_up = Some(GiveUp::TokenCap);
        }
        Ok(decision)
    }

    fn executed(&mut self, done: &Executed<'_>) {
        self.turns.executed(done);
        let keep = self.settings.prompt.history_frames;
        let turn_image = self.images.turn.take();
        if keep == 0 || self.settings.prompt.observation == ObservationMode::Text {
            return;
        }
        // The frame this action was taken on: the prompt's for the first action of a reply, a later one for the
        // rest of a plan.
        let past = &mut self.images.past;
        match (turn_image, done.acted_on) {
            (Some(url), _) => past.push(url),
            (None, Some(frame)) => past.push(Arc::new(frame.data_url())),
            (None, None) => {}
        }
        let excess = past.len().saturating_sub(keep);
        past.drain(..excess);
    }
}

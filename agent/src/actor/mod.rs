//! The actor seam: who chooses the next action. A model ([`ModelActor`]: prompt, client, parser) and a model-free
//! policy ([`PolicyActor`]: the oracle, the random baseline, any scripted [`praxis_envs::Policy`]) are both actors,
//! so both go through the one episode loop ([`crate::episode_loop`]), runner, run directory, recordings and scoring.
//!
//! Threading: an [`Actor`] is shared by every episode in flight (`Send + Sync`); [`Actor::start`] makes the
//! per-episode [`EpisodeActor`], which is used from that episode's task only. `decide` is async because a model
//! call is I/O; a policy decides at once (its planning is a few microseconds of grid search, not simulator work).
//!
//! Failure rules: an unusable model reply is not a failure but a [`Decision`] with no action and the reason
//! ([`Decision::unusable`]); it costs a step of the budget. [`ActorError::Episode`] ends the episode as errored and
//! the run goes on; [`ActorError::Fatal`] stops the whole run (a server refusal no retry can fix).

mod model;
mod policy;

use std::future::Future;

use praxis_envs::{Action, WorldState};
use praxis_episodes::Episode;
use praxis_frames::{EncodedFrame, ImageFormat};
use serde::{Deserialize, Serialize};

pub use model::{ModelActor, ModelSettings};
pub use policy::{PolicyActor, PolicyKind};

use crate::client::{ModelError, ServerProfile};
use crate::parse::ReplyErrorKind;

/// What an actor is shown at the start of a turn.
pub struct View<'a> {
    /// The episode.
    pub episode: &'a Episode,
    /// The 1-based step about to be taken.
    pub step: u32,
    /// The frame encoded for the model (`None` when the actor asked for no frames, see [`Actor::frame_format`]).
    pub frame: Option<&'a EncodedFrame>,
    /// The world's text description, when the backend gives one.
    pub text: Option<&'a str>,
    /// The privileged world state (what an oracle plans over; a model never sees it).
    pub world: &'a WorldState,
    /// The episode's numbered skill list as its env numbers it (empty for the function-call interface).
    pub skills: &'a [String],
}

/// What a model call left for the step trace (all empty for a policy).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CallTrace {
    /// The turn's prompt text (images left out).
    pub prompt: String,
    /// The reply exactly as received (content and tool calls).
    pub raw_reply: Option<String>,
    /// The model's reasoning.
    pub reasoning: Option<String>,
    /// The server's finish reason.
    pub finish_reason: Option<String>,
    /// Latency of the call, milliseconds.
    pub latency_ms: u64,
    /// Prompt tokens.
    pub prompt_tokens: u64,
    /// Completion tokens.
    pub completion_tokens: u64,
    /// HTTP attempts (0: no model call).
    pub attempts: u32,
    /// Images the request carried.
    pub images: u32,
    /// The normalisations that made the reply readable (see [`crate::parse::Normalisation`]).
    pub normalised: Vec<String>,
    /// The server's own speeds for the call, when it reports them.
    pub speeds: Option<crate::client::ServerSpeeds>,
}

/// An actor's answer to one turn.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Decision {
    /// The actions to execute in order (a plan may hold several); empty exactly when `unusable` is set.
    pub actions: Vec<Action>,
    /// What the model call left for the trace.
    pub call: CallTrace,
    /// Why the reply held no usable action: the step is recorded as invalid and costs budget.
    pub unusable: Option<ReplyErrorKind>,
    /// The actor gives up after this turn (too many unusable replies in a row): the episode ends, scored as it is.
    pub give_up: bool,
}

/// Why an actor could not decide.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActorError {
    /// This episode cannot go on (the server's retries ran out, a frame could not be encoded): it ends errored.
    #[error("{0}")]
    Episode(String),
    /// Nothing can go on: the run stops (the model server refused in a way no retry can fix).
    #[error(transparent)]
    Fatal(ModelError),
}

/// The per-episode side of an actor.
pub trait EpisodeActor: Send {
    /// Chooses this turn's actions.
    fn decide(&mut self, view: &View<'_>) -> impl Future<Output = Result<Decision, ActorError>> + Send;

    /// Told of each executed action, in order: whether the world accepted it, its reason if not, a skill's
    /// feedback as the agent is shown it (skills only), and the frame it was taken on (the first action of a turn
    /// is taken on the turn's frame, later ones of a plan on the frame the previous action left).
    fn executed(
        &mut self,
        action: &Action,
        valid: bool,
        reason: Option<&str>,
        feedback: Option<&str>,
        acted_on: Option<&EncodedFrame>,
    );
}

/// Who acts: shared by every episode of a run.
pub trait Actor: Send + Sync + 'static {
    /// The per-episode state.
    type Episode: EpisodeActor + 'static;

    /// Starts an episode. `seed` is the episode's seed (a random policy draws from it).
    fn start(&self, episode: &Episode, seed: u64) -> Self::Episode;

    /// How frames must be encoded for this actor (`None`: it looks at none, so none are encoded for it).
    fn frame_format(&self) -> Option<ImageFormat>;

    /// What the run manifest records of this actor (a resumed run must have the same).
    fn manifest(&self) -> ActorManifest;

    /// Checked once before a run: `Err` when every episode would fail (a model server that does not answer).
    fn check(&self) -> impl Future<Output = Result<(), ModelError>> + Send {
        std::future::ready(Ok(()))
    }
}

/// The actor as the run manifest names it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ActorManifest {
    /// A model behind an OpenAI-compatible server.
    Model {
        /// Served model name.
        model: String,
        /// Server base URL.
        base_url: String,
        /// Server dialect.
        profile: String,
        /// Prompt template version.
        prompt_version: String,
        /// SHA-256 of everything the prompt builder adds (templates and the constants it fills in).
        prompt_sha256: String,
        /// Prompt, decoding and reply-handling settings.
        settings: ModelSettings,
    },
    /// A model-free policy.
    Policy {
        /// `oracle` or `random`.
        policy: String,
    },
}

impl ActorManifest {
    /// A model actor's entry.
    pub fn model(model: &str, base_url: &str, profile: ServerProfile, settings: &ModelSettings) -> Self {
        Self::Model {
            model: model.to_string(),
            base_url: base_url.to_string(),
            profile: profile.as_str().to_string(),
            prompt_version: crate::prompt::PROMPT_VERSION.to_string(),
            prompt_sha256: crate::prompt::prompt_sha256(),
            settings: settings.clone(),
        }
    }

    /// A short name for tables and directory names: the model or the policy.
    pub fn name(&self) -> &str {
        match self {
            Self::Model { model, .. } => model,
            Self::Policy { policy } => policy,
        }
    }
}

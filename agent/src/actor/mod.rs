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
mod turn_tokens;

use std::future::Future;

use praxis_episodes::Episode;
use praxis_frames::ImageFormat;
use serde::{Deserialize, Serialize};

pub use crate::model_settings::ModelSettings;
pub use crate::turn::{ActorError, CallTrace, Decision, EpisodeFault, Executed, View};
pub use model::{ModelActor, ModelEpisode};
pub use policy::{PolicyActor, PolicyKind};

use crate::client::{ModelError, ServerProfile};
use crate::interface::Interface;

/// The per-episode side of an actor.
pub trait EpisodeActor: Send {
    /// Chooses this turn's actions.
    fn decide(&mut self, view: &View<'_>) -> impl Future<Output = Result<Decision, ActorError>> + Send;

    /// Told of each executed action, in order.
    fn executed(&mut self, done: &Executed<'_>);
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
        settings: Box<ModelSettings>,
    },
    /// A model-free policy.
    Policy {
        /// `oracle` or `random`.
        policy: String,
    },
    /// An agent outside praxis acting through `praxis serve` (a trainer's client): each observation carries the
    /// request a model would be sent with these settings, and its replies are read as a model's.
    Served {
        /// The protocol the server spoke (`openenv`).
        protocol: String,
        /// Prompt template version.
        prompt_version: String,
        /// SHA-256 of everything the prompt builder adds.
        prompt_sha256: String,
        /// Prompt and reply-handling settings.
        settings: Box<ModelSettings>,
    },
}

impl ActorManifest {
    /// A model actor's entry, asked in `interface` (whose prompt it records).
    pub fn model(
        model: &str,
        base_url: &str,
        profile: ServerProfile,
        settings: &ModelSettings,
        interface: &dyn Interface,
    ) -> Self {
        // EmbodiedBench's planner writes its own prompt: its files' hash identifies it.
        let prompt = match &settings.embodiedbench {
            Some(planner) => crate::interface::PromptId { version: "embodiedbench", sha256: planner.0.sha256.clone() },
            None => interface.prompt_id(),
        };
        Self::Model {
            model: model.to_string(),
            base_url: base_url.to_string(),
            profile: profile.as_str().to_string(),
            prompt_version: prompt.version.to_string(),
            prompt_sha256: prompt.sha256,
            settings: Box::new(settings.clone()),
        }
    }

    /// A served agent's entry: `protocol`'s clients, asked in `interface` with `settings`.
    pub fn served(protocol: &str, settings: &ModelSettings, interface: &dyn Interface) -> Self {
        let prompt = interface.prompt_id();
        Self::Served {
            protocol: protocol.to_string(),
            prompt_version: prompt.version.to_string(),
            prompt_sha256: prompt.sha256,
            settings: Box::new(settings.clone()),
        }
    }

    /// A short name for tables and directory names: the model, the policy, or `served`.
    pub fn name(&self) -> &str {
        match self {
            Self::Model { model, .. } => model,
            Self::Policy { policy } => policy,
            Self::Served { .. } => "served",
        }
    }
}

//! What one turn passes between the loop and an actor: what the actor is shown ([`View`]), what it answers
//! ([`Decision`], with the model call's [`CallTrace`]), why it could not ([`ActorError`]), and what became of each
//! action it chose ([`Executed`]). A leaf module: the actors and the action interfaces both build on it.

use praxis_envs::{Action, WorldState};
use praxis_episodes::Episode;
use praxis_frames::EncodedFrame;

use crate::client::{ModelError, ServerSpeeds};
use crate::parse::ReplyErrorKind;

/// What an actor is shown at the start of a turn.
pub struct View<'a> {
    /// The episode.
    pub episode: &'a Episode,
    /// The 1-based step about to be taken.
    pub step: u32,
    /// The frame encoded for the model (`None` when the actor asked for no frames, see
    /// [`crate::actor::Actor::frame_format`]).
    pub frame: Option<&'a EncodedFrame>,
    /// The world's text description, when the backend gives one.
    pub text: Option<&'a str>,
    /// The frame's width and height, pixels.
    pub frame_size: [u32; 2],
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
    pub speeds: Option<ServerSpeeds>,
    /// The turn as tokens (`--record-tokens`).
    pub tokens: Option<Box<praxis_episodes::record::TurnTokens>>,
    /// Requests of the turn after its first, where its interface's protocol asked again within the turn
    /// ([`crate::interface::ModelTurns::correction`]); the figures above count them all, the reply is the last's.
    pub corrections: u32,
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
    /// The actor asks for no turn after this one: the episode ends once this turn's actions ran, scored as it is.
    pub give_up: Option<GiveUp>,
}

/// Why an actor asks for no further turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GiveUp {
    /// `max_consecutive_invalid` unusable replies in a row.
    UnusableReplies,
    /// The episode's model calls reached `max_episode_tokens` (the row says so).
    TokenCap,
}

/// Why an actor could not decide.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActorError {
    /// This episode cannot go on: it ends errored.
    #[error(transparent)]
    Episode(EpisodeFault),
    /// Nothing can go on: the run stops (the model server refused in a way no retry can fix).
    #[error(transparent)]
    Fatal(ModelError),
}

/// Why one episode cannot go on, each cause with what its message is made of.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EpisodeFault {
    /// The model server failed, its retries spent.
    #[error(transparent)]
    Model(ModelError),
    /// The model needs a frame, and none was encoded.
    #[error("no frame was encoded for the model")]
    NoFrame,
    /// The skill oracle was asked of an episode without a house scene.
    #[error(
        "the skill oracle plans over a house scene, and this episode is another harness's (it has none): run it \
         with a model, or the random policy"
    )]
    NoScene,
    /// EmbodiedBench's planner sends PNG frames, and this run encodes another format.
    #[error("EmbodiedBench's planner sends PNG frames and this run encodes {mime}: leave the image format at png")]
    NotPng {
        /// The run's frames' type.
        mime: String,
    },
    /// EmbodiedBench's planner could not build the prompt.
    #[error("EmbodiedBench's planner could not build the prompt: {message}")]
    Planner {
        /// What the planner said.
        message: String,
    },
    /// A benchmark's installed code could not build the prompt (VIGIL's `vigil.agent.prompts`).
    #[error("{whose} could not build the prompt: {message}")]
    InstalledPrompt {
        /// Whose code.
        whose: &'static str,
        /// What it said.
        message: String,
    },
    /// The agent that acts went away (a served session that closed or was ended).
    #[error("abandoned: {why}")]
    Abandoned {
        /// What ended it.
        why: String,
    },
}

/// One executed action as its actor is told of it.
#[derive(Debug, Clone, Copy)]
pub struct Executed<'a> {
    /// The action.
    pub action: &'a Action,
    /// Whether the world accepted it.
    pub valid: bool,
    /// The world's reason when it did not.
    pub reason: Option<&'a str>,
    /// A skill's feedback as the agent is shown it (the skill interface only).
    pub feedback: Option<&'a str>,
    /// The frame it was taken on: the turn's for the first action of a turn, the one the previous action left for
    /// the later ones of a plan.
    pub acted_on: Option<&'a EncodedFrame>,
}

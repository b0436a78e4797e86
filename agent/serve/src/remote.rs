//! The served agent as the episode loop sees it: a model actor whose "server" is the session's client.
//!
//! Each turn the loop asks [`RemoteEpisode::decide`]; it notes what the turn shows (frame, text, skills, goal
//! progress), then asks an ordinary [`ModelEpisode`], which builds the request exactly as `praxis run` would and
//! sends it to its [`ModelClient`]: here a [`TurnLink`], which hands the turn to the session and waits for the
//! client's step. The client's answer comes back as the assistant message, and the model actor reads it as it
//! reads any model's reply. So the prompt a trainer is shown, the reading of its replies, the feedback, the
//! history and the give-up rules are `praxis run`'s own, and the loop (budgets, goal checks, scoring,
//! recording) is the same loop.

use std::sync::{Arc, Mutex};

use praxis_agent::AssistantMessage;
use praxis_agent::actor::{
    Actor, ActorError, ActorManifest, Decision, EpisodeActor, Executed, ModelActor, ModelEpisode, ModelSettings, View,
};
use praxis_agent::client::{ChatRequest, ModelClient, ModelError, ModelReply, ServerProfile, Usage};
use praxis_agent::interface::goal_progress;
use praxis_envs::Predicate;
use praxis_episodes::Episode;
use tokio::sync::{mpsc, oneshot};

use praxis_agent::episode_loop::FinishedEpisode;

/// What an episode task tells its session.
pub enum Event {
    /// A turn: the client is to act.
    Turn(Box<Turn>),
    /// The episode ended (its row is written).
    Finished(Box<FinishedEpisode>),
}

/// One turn as the session shows it to the client.
pub struct Turn {
    /// What the turn shows.
    pub shown: Shown,
    /// The chat-completions body `praxis run` would send for this turn, in the server's dialect, as written.
    pub request: Box<serde_json::value::RawValue>,
    /// Where the client's answer goes.
    pub answer: oneshot::Sender<Answer>,
}

/// What a turn shows besides the request.
#[derive(Debug, Clone, Default)]
pub struct Shown {
    /// The 1-based step about to be taken.
    pub step: u32,
    /// The frame as the model would get it (`None`: none was encoded).
    pub frame: Option<praxis_frames::EncodedFrame>,
    /// The world's text description, when the backend gives one.
    pub text: Option<String>,
    /// The episode's numbered skills (skill episodes).
    pub skills: Vec<String>,
    /// The fraction of the goal's parts that hold now (the dense reward's potential).
    pub progress: f64,
    /// The actions run since the last turn, with their feedback as the agent is shown it.
    pub executed: Vec<ExecutedAction>,
}

/// An action the last step ran.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecutedAction {
    /// Canonical text (`navigate(forward, 2)`, `skill(3)`).
    pub action: String,
    /// A skill's feedback as the agent is shown it (skill episodes; function-call episodes show none).
    pub feedback: Option<String>,
}

/// The client's answer to a turn.
pub enum Answer {
    /// Its reply.
    Reply(AssistantMessage),
    /// It will not answer (it reset, closed, went idle, or the server is shutting down): the episode ends
    /// errored with this reason.
    Abandon(String),
}

/// The model client of one served episode: a request goes to the session as a [`Turn`].
pub struct TurnLink {
    events: mpsc::Sender<Event>,
    profile: ServerProfile,
    /// The model name written into the request bodies shown.
    model: String,
    /// What the current turn shows, set by [`RemoteEpisode::decide`] just before the model actor asks.
    shown: Mutex<Option<Shown>>,
    /// Why the client will not answer, once it will not.
    abandoned: Mutex<Option<String>>,
}

impl ModelClient for TurnLink {
    async fn complete(&self, request: &ChatRequest) -> Result<ModelReply, ModelError> {
        let shown = self.shown.lock().ok().and_then(|mut s| s.take()).unwrap_or_default();
        let body = self.profile.body_bytes(&self.model, request).map_err(|e| ModelError::Request(e.to_string()))?;
        let text = String::from_utf8(body).map_err(|e| ModelError::Request(e.to_string()))?;
        let request = serde_json::value::RawValue::from_string(text).map_err(|e| ModelError::Request(e.to_string()))?;
        let (answer, reply) = oneshot::channel();
        let turn = Turn { shown, request, answer };
        let why = if self.events.send(Event::Turn(Box::new(turn))).await.is_err() {
            "the session closed".to_string()
        } else {
            match reply.await {
                Ok(Answer::Reply(message)) => {
                    return Ok(ModelReply {
                        message,
                        finish_reason: None,
                        usage: Usage::default(),
                        latency_ms: 0,
                        attempts: 1,
                        speeds: None,
                        tokens: None,
                    });
                }
                Ok(Answer::Abandon(why)) => why,
                Err(_) => "the session closed".to_string(),
            }
        };
        if let Ok(mut a) = self.abandoned.lock() {
            *a = Some(why.clone());
        }
        Err(ModelError::BadReply(why))
    }
}

/// One served episode's actor.
pub struct RemoteEpisode {
    inner: ModelEpisode<TurnLink>,
    link: Arc<TurnLink>,
    goal: Option<Predicate>,
    executed: Vec<ExecutedAction>,
}

impl RemoteEpisode {
    /// The actor of `episode` (seeded with `seed`, as `praxis run` seeds it), asked with `settings`; its turns go
    /// to `events`, their request bodies in `profile`'s dialect naming `model`.
    pub fn new(
        episode: &Episode,
        seed: u64,
        settings: &ModelSettings,
        manifest: &ActorManifest,
        events: mpsc::Sender<Event>,
        (profile, model): (ServerProfile, &str),
    ) -> Self {
        let link = Arc::new(TurnLink {
            events,
            profile,
            model: model.to_string(),
            shown: Mutex::new(None),
            abandoned: Mutex::new(None),
        });
        let actor = ModelActor::new(Arc::clone(&link), settings.clone(), manifest.clone());
        Self { inner: actor.start(episode, seed), link, goal: episode.goal.clone(), executed: Vec::new() }
    }
}

impl EpisodeActor for RemoteEpisode {
    async fn decide(&mut self, view: &View<'_>) -> Result<Decision, ActorError> {
        let shown = Shown {
            step: view.step,
            frame: view.frame.cloned(),
            text: view.text.map(str::to_string),
            skills: view.skills.to_vec(),
            progress: goal_progress(self.goal.as_ref(), view.world),
            executed: std::mem::take(&mut self.executed),
        };
        if let Ok(mut s) = self.link.shown.lock() {
            *s = Some(shown);
        }
        let decided = self.inner.decide(view).await;
        // The model actor words a failed call as a server's; the session's reason is the true one.
        let abandoned = self.link.abandoned.lock().ok().and_then(|mut a| a.take());
        match (decided, abandoned) {
            (Err(ActorError::Episode(_)), Some(why)) => {
                Err(ActorError::Episode(praxis_agent::actor::EpisodeFault::Abandoned { why }))
            }
            (decided, _) => decided,
        }
    }

    fn executed(&mut self, done: &Executed<'_>) {
        self.inner.executed(done);
        self.executed
            .push(ExecutedAction { action: done.action.to_string(), feedback: done.feedback.map(str::to_string) });
    }
}

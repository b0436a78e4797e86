//! One client's session: a WebSocket, at most one episode in play at a time.
//!
//! The session reads the client's messages in order and answers each. A `reset` starts a play on an env from
//! the server's pool (ending the one in play first, written errored as abandoned); a `step` hands the client's
//! action to the play's pending turn and waits for the next turn or the end. A message that cannot be read, or an
//! action outside the episode's interface, is answered with an error and changes nothing. When the client goes
//! (closes, disconnects, idles past the timeout) or the server stops, the play in progress is ended the same way.

use std::sync::Arc;
use std::time::Duration;

use axum::extract::ws::{Message, WebSocket};
use praxis_agent::episode_loop::{Recorder, run_episode};
use praxis_agent::results::EpisodeResult;
use praxis_episodes::{Episode, episode_seed};
use serde_json::{Value, json};
use tokio::sync::{mpsc, oneshot};

use crate::Shared;
use crate::observation::{Play, end_reward, turn_reward};
use crate::remote::{Answer, Event, RemoteEpisode, Turn};
use crate::wire::{ErrorCode, Incoming, ResetRequest, WireError, observation_text, read_action, read_incoming};

/// The play in progress, as the session follows it.
struct Playing {
    play: Play,
    events: mpsc::Receiver<Event>,
    /// The turn waiting for the client's action (`None` once the play ended).
    pending: Option<oneshot::Sender<Answer>>,
    /// The skills the last turn showed.
    skills: Vec<String>,
    /// The progress the last turn showed.
    progress: f64,
    /// Steps taken before the last turn.
    steps: u32,
    /// The row, once the play ended.
    result: Option<EpisodeResult>,
}

/// Drives one WebSocket until the client goes or the server stops; then ends the play in progress, if any, for
/// that reason.
pub async fn run(mut socket: WebSocket, shared: Arc<Shared>) {
    let mut session = Session { shared: Arc::clone(&shared), playing: None };
    let mut stop = shared.stop.clone();
    let idle = Duration::from_secs_f64(shared.idle_timeout_secs.max(0.001));
    let disconnected = "the client disconnected".to_string();
    let why = loop {
        if *stop.borrow() {
            break "the server shut down".to_string();
        }
        let received = tokio::select! {
            r = tokio::time::timeout(idle, socket.recv()) => r,
            _ = stop.changed() => continue,
        };
        let reply = match received {
            Err(_) => {
                let why = format!("the session was idle for {} s", shared.idle_timeout_secs);
                let _ =
                    socket.send(Message::Text(WireError::new(ErrorCode::SessionError, &why).to_text().into())).await;
                break why;
            }
            Ok(None | Some(Err(_)) | Some(Ok(Message::Close(_)))) => break disconnected,
            Ok(Some(Ok(Message::Text(text)))) => match session.handle(text.as_str()).await {
                Some(reply) => reply,
                None => break "the client closed the session".to_string(),
            },
            Ok(Some(Ok(Message::Binary(_)))) => {
                WireError::new(ErrorCode::InvalidJson, "send JSON text messages, not binary ones").to_text()
            }
            Ok(Some(Ok(_))) => continue, // pings are answered by the library
        };
        if socket.send(Message::Text(reply.into())).await.is_err() {
            break disconnected;
        }
    };
    session.abandon(&why).await;
    let _ = socket.send(Message::Close(None)).await;
}

struct Session {
    shared: Arc<Shared>,
    playing: Option<Playing>,
}

impl Session {
    /// The answer to one message (`None`: the client closed the session).
    async fn handle(&mut self, text: &str) -> Option<String> {
        let incoming = match read_incoming(text) {
            Ok(m) => m,
            Err(e) => return Some(e.to_text()),
        };
        Some(match incoming {
            Incoming::Close => return None,
            Incoming::Reset(request) => match self.reset(&request).await {
                Ok(text) => text,
                Err(e) => e.to_text(),
            },
            Incoming::Step(data) => match self.step(&data).await {
                Ok(text) => text,
                Err(e) => e.to_text(),
            },
            Incoming::State => crate::wire::state_text(&self.state()),
        })
    }

    async fn reset(&mut self, request: &ResetRequest) -> Result<String, WireError> {
        let shared = Arc::clone(&self.shared);
        let (index, episode) = shared.pick(request)?;
        self.abandon("the client reset before the episode ended").await;
        let playing = self.start(index, episode)?;
        self.playing = Some(playing);
        self.next(None).await
    }

    async fn step(&mut self, data: &Value) -> Result<String, WireError> {
        let no_episode = || {
            WireError::new(ErrorCode::ExecutionError, "no episode is in play: send a reset first (the last one ended)")
        };
        let playing = self.playing.as_mut().ok_or_else(no_episode)?;
        let Some(pending) = playing.pending.take() else { return Err(no_episode()) };
        let message = match read_action(
            data,
            praxis_agent::interface::of_checked(&playing.play.episode.interface),
            &playing.skills,
        ) {
            Ok(m) => m,
            Err(e) => {
                playing.pending = Some(pending);
                return Err(e);
            }
        };
        if pending.send(Answer::Reply(message)).is_err() {
            return Err(WireError::new(ErrorCode::SessionError, "the episode stopped before the action reached it"));
        }
        let before = playing.progress;
        self.next(Some(before)).await
    }

    /// Waits for the play's next turn or its end and words it (`before`: the progress before the step, `None`
    /// for a reset).
    async fn next(&mut self, before: Option<f64>) -> Result<String, WireError> {
        let kind = self.shared.reward;
        let playing = self.playing.as_mut().ok_or_else(|| WireError::new(ErrorCode::SessionError, "no play"))?;
        match playing.events.recv().await {
            Some(Event::Turn(turn)) => {
                let reward = before.map(|b| turn_reward(kind, b, turn.shown.progress));
                // The first step's reward counts from 0, parts that held at the start included, so a play's rewards
                // sum to its final progress, as its row counts it.
                if before.is_some() {
                    playing.progress = turn.shown.progress;
                }
                let Turn { mut shown, request, answer } = *turn;
                playing.steps = shown.step.saturating_sub(1);
                playing.skills = std::mem::take(&mut shown.skills);
                playing.pending = Some(answer);
                Ok(observation_text(&playing.play.turn(&shown, &playing.skills, &request), reward, false))
            }
            Some(Event::Finished(finished)) => {
                let reward = end_reward(kind, before.unwrap_or(playing.progress), &finished, &playing.play.episode);
                playing.steps = finished.result.steps;
                playing.result = Some(finished.result.clone());
                Ok(observation_text(&playing.play.end(&finished), Some(reward), true))
            }
            None => {
                playing.pending = None;
                Err(WireError::new(ErrorCode::SessionError, "the episode's task failed; send a reset to play again"))
            }
        }
    }

    /// Starts a play of `episode`, the `index`-th served: its task runs the episode loop with the client as its
    /// actor.
    fn start(&self, index: usize, episode: &Episode) -> Result<Playing, WireError> {
        let shared = Arc::clone(&self.shared);
        let play_id = shared
            .run
            .lock()
            .map_err(|_| WireError::new(ErrorCode::SessionError, "the run directory's writer failed"))?
            .start_play(&episode.id, index);
        let seed = episode_seed(&shared.manifest.pack, &episode.id);
        let interface = praxis_agent::interface::of_checked(&episode.interface);
        let budget = interface.budget(episode);
        let play = Play {
            episode: episode.clone(),
            play_id: play_id.clone(),
            max_steps: budget.max_steps,
            max_invalid: budget.max_invalid,
        };
        // The loop plays the pack's episode as it is (the env sees its own id); only what is written is named for
        // the play.
        let played = episode.clone();
        let (events, receiver) = mpsc::channel(1);
        tokio::spawn(async move {
            let env = shared.pool.take().await;
            let pack = (shared.manifest.pack.as_str(), shared.manifest.pack_sha256.as_str());
            let recorder = Recorder::open(shared.record, &shared.recordings, &play_id, pack, shared.log_frames)
                .map(|r| Recorder { env_made_with: shared.pool.factory().made_with().cloned(), ..r });
            let served = (shared.profile, shared.model.as_str());
            let mut actor =
                RemoteEpisode::new(&played, seed, &shared.settings, &shared.manifest.actor, events.clone(), served);
            let format = Some(shared.settings.prompt.image_format);
            let (env, mut finished) =
                run_episode(&mut actor, format, &shared.calls, env, &played, seed, recorder).await;
            finished.result.id = play_id;
            if let Some(env) = env {
                shared.pool.put(env);
            }
            shared.write(&finished);
            let _ = events.send(Event::Finished(Box::new(finished))).await;
        });
        Ok(Playing { play, events: receiver, pending: None, skills: Vec::new(), progress: 0.0, steps: 0, result: None })
    }

    /// Ends the play in progress, if any, as abandoned for `why`, and waits until its row is written.
    async fn abandon(&mut self, why: &str) {
        let Some(mut playing) = self.playing.take() else { return };
        let Some(pending) = playing.pending.take() else { return };
        let _ = pending.send(Answer::Abandon(why.to_string()));
        while let Some(event) = playing.events.recv().await {
            if let Event::Finished(_) = event {
                break;
            }
        }
    }

    fn state(&self) -> Value {
        let Some(p) = &self.playing else {
            return json!({"episode_id": null, "step_count": 0, "pack": self.shared.manifest.pack, "done": false});
        };
        json!({
            "episode_id": p.play.episode.id,
            "play_id": p.play.play_id,
            "step_count": p.steps,
            "pack": self.shared.manifest.pack,
            "family": p.play.episode.family.code(),
            "interface": p.play.episode.interface.as_str(),
            "max_steps": p.play.max_steps,
            "done": p.result.is_some(),
            "result": p.result,
        })
    }
}

//! The in-process fakes the unit tests of the loop, the runner, the run directory and the interfaces share: a
//! scripted actor, and calls-mini's episodes on the built-in world (no HTTP, no model). Each module's tests sit
//! beside it (`episode_loop_tests.rs` beside `episode_loop.rs`, ...).

use std::collections::VecDeque;
use std::sync::OnceLock;

use praxis_envs::{Action, WorldState};
use praxis_episodes::{Episode, Pack};
use praxis_frames::ImageFormat;

use crate::actor::{Actor, ActorError, ActorManifest, Decision, EpisodeActor, Executed, View};
use crate::client::ModelError;
use crate::parse::ReplyErrorKind;

/// The committed calls-mini pack.
pub(crate) fn calls_mini() -> &'static Pack {
    static PACK: OnceLock<Pack> = OnceLock::new();
    PACK.get_or_init(|| {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../episodes/packs/calls-mini.jsonl");
        praxis_episodes::read_pack(&path).expect("calls-mini reads")
    })
}

pub(crate) fn episode(id: &str) -> Episode {
    calls_mini().episodes.iter().find(|e| e.id == id).cloned().expect("episode in calls-mini")
}

/// One scripted turn.
#[derive(Debug, Clone)]
pub(crate) enum Turn {
    Act(Vec<Action>),
    Unusable,
    Fail(ActorError),
}

/// An actor that plays the same script in every episode, recording what it was shown.
pub(crate) struct Scripted {
    pub(crate) turns: Vec<Turn>,
    pub(crate) frames: Option<ImageFormat>,
}

pub(crate) struct ScriptedEpisode {
    pub(crate) turns: VecDeque<Turn>,
    pub(crate) seen_frames: Vec<bool>,
    pub(crate) executed: Vec<(String, bool)>,
}

impl Actor for Scripted {
    type Episode = ScriptedEpisode;
    fn start(&self, _: &Episode, _: u64) -> ScriptedEpisode {
        ScriptedEpisode { turns: self.turns.iter().cloned().collect(), seen_frames: Vec::new(), executed: Vec::new() }
    }
    fn frame_format(&self) -> Option<ImageFormat> {
        self.frames
    }
    fn manifest(&self) -> ActorManifest {
        ActorManifest::Policy { policy: "scripted".into() }
    }
}

impl EpisodeActor for ScriptedEpisode {
    async fn decide(&mut self, view: &View<'_>) -> Result<Decision, ActorError> {
        self.seen_frames.push(view.frame.is_some());
        let _: &WorldState = view.world;
        match self.turns.pop_front() {
            Some(Turn::Act(actions)) => Ok(Decision { actions, ..Decision::default() }),
            Some(Turn::Unusable) | None => {
                Ok(Decision { unusable: Some(ReplyErrorKind::NoCall), give_up: None, ..Decision::default() })
            }
            Some(Turn::Fail(e)) => Err(e),
        }
    }
    fn executed(&mut self, done: &Executed<'_>) {
        self.executed.push((done.action.to_string(), done.valid));
    }
}

pub(crate) fn turn_left() -> Action {
    Action::Navigate { direction: praxis_envs::Direction::TurnLeft, steps: 1 }
}

pub(crate) fn report_success() -> Action {
    Action::Report { status: praxis_envs::ReportStatus::Success, answer: None }
}

pub(crate) fn fatal() -> ActorError {
    ActorError::Fatal(ModelError::Fatal { status: 400, message: "no".into(), fix: "none".into() })
}

//! A model-free policy as the actor: the oracle, the seeded random baseline, or any [`Policy`].

use praxis_envs::house::{OraclePolicy, RandomPolicy};
use praxis_envs::{Action, ActionLimits, Policy};
use praxis_episodes::Episode;
use praxis_frames::{EncodedFrame, ImageFormat};
use serde::{Deserialize, Serialize};

use super::{Actor, ActorError, ActorManifest, Decision, EpisodeActor, View};

/// Which built-in policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum PolicyKind {
    /// The privileged planner: it plans over the episode's house scene, so it applies to every backend built from
    /// the same scenes (the built-in world, MuJoCo).
    Oracle,
    /// Seeded random actions (the seed is the episode's).
    Random,
}

impl PolicyKind {
    /// Name for manifests, tables and directories.
    pub fn as_str(self) -> &'static str {
        match self {
            PolicyKind::Oracle => "oracle",
            PolicyKind::Random => "random",
        }
    }
}

/// A built-in policy as a run's actor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PolicyActor {
    kind: PolicyKind,
}

impl PolicyActor {
    /// The actor for `kind`.
    pub fn new(kind: PolicyKind) -> Self {
        Self { kind }
    }
}

impl Actor for PolicyActor {
    type Episode = PolicyEpisode;

    fn start(&self, episode: &Episode, seed: u64) -> PolicyEpisode {
        let policy: Box<dyn Policy> = match self.kind {
            PolicyKind::Oracle => Box::new(OraclePolicy::new(
                episode.scene.clone(),
                episode.goal.clone(),
                episode.feasible,
                episode.expected_report.clone(),
                ActionLimits::default(),
            )),
            PolicyKind::Random => Box::new(RandomPolicy::new(seed)),
        };
        PolicyEpisode { policy }
    }

    fn frame_format(&self) -> Option<ImageFormat> {
        None
    }

    fn manifest(&self) -> ActorManifest {
        ActorManifest::Policy { policy: self.kind.as_str().to_string() }
    }
}

/// One episode of a policy.
pub struct PolicyEpisode {
    policy: Box<dyn Policy>,
}

impl EpisodeActor for PolicyEpisode {
    async fn decide(&mut self, view: &View<'_>) -> Result<Decision, ActorError> {
        Ok(Decision { actions: vec![self.policy.next_action(view.world)], ..Decision::default() })
    }

    fn executed(&mut self, _: &Action, _: bool, _: Option<&str>, _: Option<&EncodedFrame>) {}
}

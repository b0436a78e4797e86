//! A model-free policy as the actor: the oracle or the seeded random baseline, each as the episode's interface
//! plays it (the house oracle one call a turn, the skill oracle a plan a turn, a random call or skill).

use praxis_episodes::Episode;
use praxis_frames::ImageFormat;
use serde::{Deserialize, Serialize};

use super::{Actor, ActorError, ActorManifest, Decision, EpisodeActor, Executed, View};
use crate::interface::PolicyTurns;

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
        praxis_envs::variant_name::variant_name(&self)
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
        let interface = crate::interface::of_checked(&episode.interface);
        PolicyEpisode(match self.kind {
            PolicyKind::Oracle => interface.oracle(episode),
            PolicyKind::Random => interface.random(seed),
        })
    }

    fn frame_format(&self) -> Option<ImageFormat> {
        None
    }

    fn manifest(&self) -> ActorManifest {
        ActorManifest::Policy { policy: self.kind.as_str().to_string() }
    }
}

/// One episode of a policy, as its interface plays it.
pub struct PolicyEpisode(Box<dyn PolicyTurns>);

impl EpisodeActor for PolicyEpisode {
    async fn decide(&mut self, view: &View<'_>) -> Result<Decision, ActorError> {
        let actions = self.0.decide(view)?;
        Ok(Decision { actions, ..Decision::default() })
    }

    fn executed(&mut self, _: &Executed<'_>) {}
}

//! A model-free policy as the actor: the oracle, the seeded random baseline, or any [`Policy`]. For an episode of
//! the skill interface the oracle is the skill oracle (a plan a turn, by skill id) and the baseline draws one skill
//! id a turn.

use praxis_envs::house::skill_oracle::SkillOracle;
use praxis_envs::house::skills::skill_id;
use praxis_envs::house::{OraclePolicy, RandomPolicy, RandomSkills};
use praxis_envs::{Action, ActionLimits, Policy, Predicate};
use praxis_episodes::{Episode, Interface};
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
        if episode.interface == Interface::Skills {
            return PolicyEpisode::Skills(Box::new(match self.kind {
                // The skill oracle plans over a house scene: an external episode (EmbodiedBench's) has none.
                PolicyKind::Oracle if episode.external.is_some() => SkillPolicy::NoOracle,
                PolicyKind::Oracle => {
                    let goal = episode.goal.clone().unwrap_or(Predicate::All(Vec::new()));
                    SkillPolicy::Oracle(SkillOracle::new(episode.scene.clone(), goal, episode.skill_set))
                }
                PolicyKind::Random => SkillPolicy::Random(RandomSkills::new(seed)),
            }));
        }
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
        PolicyEpisode::Calls(policy)
    }

    fn frame_format(&self) -> Option<ImageFormat> {
        None
    }

    fn manifest(&self) -> ActorManifest {
        ActorManifest::Policy { policy: self.kind.as_str().to_string() }
    }
}

/// One episode of a policy.
pub enum PolicyEpisode {
    /// Function calls, one a turn.
    Calls(Box<dyn Policy>),
    /// Skills.
    Skills(Box<SkillPolicy>),
}

/// A policy of the skill interface.
pub enum SkillPolicy {
    /// The skill oracle, its skills turned into ids by name in the episode's list.
    Oracle(SkillOracle),
    /// The oracle asked of an episode it cannot plan (no house scene).
    NoOracle,
    /// One random skill a turn.
    Random(RandomSkills),
}

impl EpisodeActor for PolicyEpisode {
    async fn decide(&mut self, view: &View<'_>) -> Result<Decision, ActorError> {
        let actions = match self {
            PolicyEpisode::Calls(policy) => vec![policy.next_action(view.world)],
            PolicyEpisode::Skills(skills) => match skills.as_mut() {
                SkillPolicy::Random(r) => vec![Action::Skill { id: r.next_skill(view.skills.len() as u32) }],
                SkillPolicy::NoOracle => {
                    return Err(ActorError::Episode(
                        "the skill oracle plans over a house scene, and this episode is another harness's (it has \
                         none): run it with a model, or --policy random"
                            .into(),
                    ));
                }
                SkillPolicy::Oracle(oracle) => {
                    let plan = oracle.next_plan(view.world);
                    let ids: Option<Vec<Action>> =
                        plan.iter().map(|s| skill_id(view.skills, s).map(|id| Action::Skill { id })).collect();
                    // A skill not in the list would be the oracle's bug: the plan is then empty and the episode ends.
                    ids.unwrap_or_default()
                }
            },
        };
        Ok(Decision { actions, ..Decision::default() })
    }

    fn executed(&mut self, _: &Action, _: bool, _: Option<&str>, _: Option<&str>, _: Option<&EncodedFrame>) {}
}

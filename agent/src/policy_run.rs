//! Running a pack with a model-free policy (oracle or random) on any backend.

use praxis_envs::house::{OraclePolicy, RandomPolicy};
use praxis_envs::{ActionLimits, Env, EnvFactory, Policy, rollout};
use praxis_episodes::{Episode, episode_seed};

use crate::results::EpisodeResult;
use crate::score::{EpisodeEvidence, GivenReport, score_episode};

/// Which built-in policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyKind {
    /// Privileged planner.
    Oracle,
    /// Seeded random actions.
    Random,
}

impl PolicyKind {
    /// Name for results and directories.
    pub fn as_str(self) -> &'static str {
        match self {
            PolicyKind::Oracle => "oracle",
            PolicyKind::Random => "random",
        }
    }
}

/// Runs one episode on `world` and scores it. The oracle plans over the episode's house scene, so it applies to
/// every backend built from the same scenes (the built-in world, MuJoCo).
pub fn run_policy_episode(pack_name: &str, episode: &Episode, kind: PolicyKind, world: &mut dyn Env) -> EpisodeResult {
    let seed = episode_seed(pack_name, &episode.id);
    let mut policy: Box<dyn Policy> = match kind {
        PolicyKind::Oracle => Box::new(OraclePolicy::new(
            episode.scene.clone(),
            episode.goal.clone(),
            episode.feasible,
            episode.expected_report.clone(),
            ActionLimits::default(),
        )),
        PolicyKind::Random => Box::new(RandomPolicy::new(seed)),
    };
    let run = rollout(world, policy.as_mut(), &episode.task(), seed, episode.goal.as_ref(), episode.max_steps);
    let report = run.report.clone().map(|(status, answer)| GivenReport { status, answer });
    let steps = run.steps.len() as u32;
    let invalid = run.steps.iter().filter(|s| !s.valid).count() as u32;
    let evidence = EpisodeEvidence {
        feasible: episode.feasible,
        expected: episode.expected_report.clone(),
        goal_trace: run.goal_trace.clone(),
        report: report.clone(),
        steps,
        oracle_steps: episode.oracle_steps,
        errored: run.error.is_some(),
    };
    let score = score_episode(&evidence);
    EpisodeResult::new(episode, &score, steps, invalid, report, run.error)
}

/// Runs every episode on `workers` threads, one env per thread; results come back in pack order whatever the
/// thread count. An env that cannot be made fails the episodes of its thread as errored, with the reason.
pub fn run_policy_pack(
    pack_name: &str,
    episodes: &[Episode],
    kind: PolicyKind,
    envs: &EnvFactory,
    workers: usize,
) -> Vec<EpisodeResult> {
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<EpisodeResult>>> = Mutex::new(vec![None; episodes.len()]);
    std::thread::scope(|s| {
        for _ in 0..workers.max(1) {
            s.spawn(|| {
                let mut env = envs.make();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(episode) = episodes.get(i) else { break };
                    let result = match env.as_mut() {
                        Ok(env) => run_policy_episode(pack_name, episode, kind, env.as_mut()),
                        Err(e) => errored(episode, e.to_string()),
                    };
                    if let Ok(mut slots) = slots.lock() {
                        slots[i] = Some(result);
                    }
                }
            });
        }
    });
    slots.into_inner().unwrap_or_default().into_iter().flatten().collect()
}

fn errored(episode: &Episode, error: String) -> EpisodeResult {
    let evidence = EpisodeEvidence {
        feasible: episode.feasible,
        expected: episode.expected_report.clone(),
        goal_trace: Vec::new(),
        report: None,
        steps: 0,
        oracle_steps: episode.oracle_steps,
        errored: true,
    };
    EpisodeResult::new(episode, &score_episode(&evidence), 0, 0, None, Some(error))
}

//! Aggregating episode scores overall and per family, with Wilson 95 % intervals.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{EpisodeScore, Outcome};

/// One scored episode with what aggregation needs besides its score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoredEpisode {
    /// Task family (`PG`, `SI`).
    pub family: String,
    /// Steps taken.
    pub steps: u32,
    /// Steps whose action was unparseable or that the world rejected.
    pub invalid_actions: u32,
    /// The fraction of the goal's conditions met at the end (skill-interface episodes).
    pub progress: Option<f64>,
    /// Plans asked for (skill-interface episodes).
    pub planner_calls: Option<u32>,
    /// The episode's score.
    pub score: EpisodeScore,
}

/// A proportion with its Wilson 95 % interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    /// successes / n (0 when n = 0).
    pub value: f64,
    /// Count of successes.
    pub successes: u32,
    /// Count of trials.
    pub n: u32,
    /// Wilson 95 % interval.
    pub ci95: [f64; 2],
}

impl Rate {
    fn new(successes: u32, n: u32) -> Self {
        let (lo, hi) = wilson_95(successes, n);
        let value = if n == 0 { 0.0 } else { f64::from(successes) / f64::from(n) };
        Self { value, successes, n, ci95: [lo, hi] }
    }
}

/// Figures for a set of episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilyStats {
    /// Episodes, errored ones included.
    pub episodes: u32,
    /// Errored episodes (excluded from every rate).
    pub errored: u32,
    /// World completion over feasible, non-errored episodes; `None` when there are none.
    pub w: Option<Rate>,
    /// Benchmark success over non-errored episodes.
    pub b: Rate,
    /// Report accuracy over non-errored episodes: the terminal report's status matches the final world state.
    pub report_accuracy: Rate,
    /// Mean efficiency-weighted B (SPL-B) over non-errored episodes.
    pub spl_b: f64,
    /// Count per outcome, every outcome listed.
    pub outcomes: BTreeMap<Outcome, u32>,
    /// Invalid steps / all steps, over non-errored episodes.
    pub invalid_action_rate: f64,
    /// Mean steps over non-errored episodes.
    pub mean_steps: f64,
    /// Mean progress over non-errored skill-interface episodes (none without any).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_progress: Option<f64>,
    /// Mean plans asked for, over the same episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_planner_calls: Option<f64>,
    /// Mean invalid actions per episode, over the same episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_invalid: Option<f64>,
}

/// Overall and per-family figures; families sorted by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Every episode.
    pub overall: FamilyStats,
    /// Per family.
    pub families: BTreeMap<String, FamilyStats>,
}

/// Wilson score interval at 95 % for `successes` of `n`; `(0, 1)` when `n = 0`.
pub fn wilson_95(successes: u32, n: u32) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let n_f = f64::from(n);
    let p = f64::from(successes) / n_f;
    let denom = 1.0 + z * z / n_f;
    let centre = (p + z * z / (2.0 * n_f)) / denom;
    let half = z * (p * (1.0 - p) / n_f + z * z / (4.0 * n_f * n_f)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

fn stats<'a>(episodes: impl Iterator<Item = &'a ScoredEpisode>) -> FamilyStats {
    let mut outcomes: BTreeMap<Outcome, u32> = Outcome::ALL.iter().map(|o| (*o, 0)).collect();
    let (mut total, mut errored, mut w_n, mut w_k, mut b_n, mut b_k) = (0u32, 0u32, 0u32, 0u32, 0u32, 0u32);
    let mut reports_correct = 0u32;
    let (mut score_sum, mut steps, mut invalid) = (0.0f64, 0u64, 0u64);
    let (mut skill_n, mut progress, mut calls, mut skill_invalid) = (0u32, 0.0f64, 0u64, 0u64);
    for e in episodes {
        total += 1;
        *outcomes.entry(e.score.outcome).or_default() += 1;
        if e.score.outcome == Outcome::Errored {
            errored += 1;
            continue;
        }
        if let Some(w) = e.score.w {
            w_n += 1;
            w_k += u32::from(w);
        }
        b_n += 1;
        b_k += u32::from(e.score.b);
        reports_correct += u32::from(e.score.report_correct);
        score_sum += e.score.spl_b;
        steps += u64::from(e.steps);
        invalid += u64::from(e.invalid_actions);
        if let Some(p) = e.progress {
            skill_n += 1;
            progress += p;
            calls += u64::from(e.planner_calls.unwrap_or(0));
            skill_invalid += u64::from(e.invalid_actions);
        }
    }
    let skill_mean = |x: f64| (skill_n > 0).then(|| x / f64::from(skill_n));
    let per = |x: f64, n: u32| if n == 0 { 0.0 } else { x / f64::from(n) };
    FamilyStats {
        episodes: total,
        errored,
        w: (w_n > 0).then(|| Rate::new(w_k, w_n)),
        b: Rate::new(b_k, b_n),
        report_accuracy: Rate::new(reports_correct, b_n),
        spl_b: per(score_sum, b_n),
        outcomes,
        invalid_action_rate: if steps == 0 { 0.0 } else { invalid as f64 / steps as f64 },
        mean_steps: per(steps as f64, b_n),
        mean_progress: skill_mean(progress),
        mean_planner_calls: skill_mean(calls as f64),
        mean_invalid: skill_mean(skill_invalid as f64),
    }
}

/// Aggregates overall and per family.
pub fn aggregate(episodes: &[ScoredEpisode]) -> Summary {
    let mut names: Vec<&str> = episodes.iter().map(|e| e.family.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    let families =
        names.into_iter().map(|f| (f.to_string(), stats(episodes.iter().filter(|e| e.family == f)))).collect();
    Summary { overall: stats(episodes.iter()), families }
}

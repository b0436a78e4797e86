//! One line of `results.jsonl` per finished episode (read back by [`crate::run_dir::read_results`], the one reader
//! every command uses), and `summary.json`'s text.
//!
//! The row lives here, beside the scorer whose types it embeds; praxis-episodes owns packs and recordings.

use praxis_episodes::{Episode, Family};
use serde::{Deserialize, Serialize};

use crate::score::{EpisodeScore, GivenReport, Outcome, ScoredEpisode, Summary};

/// A finished episode's result. Timing lives elsewhere so that this row is identical across runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Episode id.
    pub id: String,
    /// Family.
    pub family: Family,
    /// Whether the goal was reachable.
    pub feasible: bool,
    /// World completion (`null` for infeasible and errored episodes).
    pub w: Option<bool>,
    /// Benchmark success.
    pub b: bool,
    /// Outcome class.
    pub outcome: Outcome,
    /// The terminal report's status matches the final world state (report accuracy's numerator).
    pub report_correct: bool,
    /// Efficiency-weighted B: B × min(1, oracle steps / steps).
    pub spl_b: f64,
    /// Steps taken (a skill episode: the skills it ran).
    pub steps: u32,
    /// Steps whose action was invalid (unparseable or refused by the world; a skill episode: failed skills and
    /// unusable replies).
    pub invalid_actions: u32,
    /// The oracle's steps for this episode.
    pub oracle_steps: u32,
    /// The goal held at some step.
    pub attained_ever: bool,
    /// The terminal report, if any.
    pub report: Option<GivenReport>,
    /// The error that ended the episode, if any.
    pub error: Option<String>,
    /// The fraction of the goal's conditions met at the end (skill-interface episodes: EmbodiedBench's progress).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub progress: Option<f64>,
    /// How many times the actor was asked for a plan (skill-interface episodes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner_calls: Option<u32>,
    /// What ended the episode before its goal, report or budget did: `max_episode_tokens` (the spend guard).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ended_by: Option<String>,
    /// The benchmark's own settlement and figures, where its interface settles episodes (VIGIL's settlement, score
    /// and labels).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settlement: Option<serde_json::Value>,
}

impl EpisodeResult {
    /// Builds the row from an episode and its score.
    pub fn new(
        episode: &Episode,
        score: &EpisodeScore,
        steps: u32,
        invalid_actions: u32,
        report: Option<GivenReport>,
        error: Option<String>,
    ) -> Self {
        Self {
            id: episode.id.clone(),
            family: episode.family.clone(),
            feasible: episode.feasible,
            w: score.w,
            b: score.b,
            outcome: score.outcome,
            report_correct: score.report_correct,
            spl_b: score.spl_b,
            steps,
            invalid_actions,
            oracle_steps: episode.oracle_steps,
            attained_ever: score.attained_ever,
            report,
            error,
            progress: None,
            planner_calls: None,
            ended_by: None,
            settlement: None,
        }
    }

    /// What aggregation needs.
    pub fn scored(&self) -> ScoredEpisode {
        ScoredEpisode {
            family: self.family.code().to_string(),
            steps: self.steps,
            invalid_actions: self.invalid_actions,
            progress: self.progress,
            planner_calls: self.planner_calls,
            score: EpisodeScore {
                w: self.w,
                attained_ever: self.attained_ever,
                b: self.b,
                outcome: self.outcome,
                report_correct: self.report_correct,
                spl_b: self.spl_b,
            },
        }
    }
}

/// The pack a run was of, as `summary.json` names it (so that `praxis compare` can tell two packs apart).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PackId {
    /// The pack's name.
    pub name: String,
    /// SHA-256 of the pack file.
    pub sha256: String,
}

/// `summary.json`'s text: the summary's fields, `pack`, and `extra` ones (a model run's usage); keys sorted.
pub fn summary_json(
    pack: &PackId,
    summary: &Summary,
    extra: &[(&str, serde_json::Value)],
) -> serde_json::Result<String> {
    let mut json = serde_json::Map::new();
    json.insert("pack".into(), serde_json::to_value(pack)?);
    if let serde_json::Value::Object(fields) = serde_json::to_value(summary)? {
        json.extend(fields);
    }
    for (k, v) in extra {
        json.insert((*k).to_string(), v.clone());
    }
    Ok(serde_json::to_string_pretty(&json)? + "\n")
}

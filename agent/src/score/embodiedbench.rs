//! A run's figures in EmbodiedBench's own layout: per episode the keys its evaluators write to
//! `results/episode_N_final_res.json`, and per subset their averages as its `summarize_result.py`
//! (`average_json_values` over every numeric key) computes them, so a user can diff praxis's numbers with their
//! own EmbodiedBench run key for key.

use std::collections::BTreeMap;
use std::path::Path;

use praxis_episodes::Family;
use praxis_episodes::external::EbSuite;
use serde::Serialize;

use crate::episode_loop::StepTrace;
use crate::interface::{Layout, LayoutError};
use crate::parse::{PlanErrorKind, ReplyErrorKind};
use crate::results::EpisodeResult;
use crate::run_dir::UsageRow;

/// One episode as EmbodiedBench's evaluator records it (its key order). Left out: `reward` (the mean of the env's
/// rewards, which praxis's adapter does not keep), `subgoal_reward` (EB-Habitat's) and `instruction` (a string,
/// which the summary skips).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EbEpisodeRecord {
    /// Failed skills plus unusable replies.
    pub num_invalid_actions: u32,
    /// 1 when the episode ended on an empty plan.
    pub empty_plan: u32,
    /// 1.0 when the goal held.
    pub task_success: f64,
    /// The row's progress (for EmbodiedBench's own episodes its env's, 0 after an empty plan or the invalid cap).
    pub task_progress: f64,
    /// Skills run.
    pub num_steps: u32,
    /// Model calls.
    pub planner_steps: u32,
    /// Replies that could not be read (but for a first id out of range, as EmbodiedBench counts them).
    pub planner_output_error: u32,
    /// `num_invalid_actions / num_steps`, 0 without steps.
    pub num_invalid_action_ratio: f64,
    /// The model calls' time (praxis's rows keep no wall clock, so that they repeat byte for byte).
    pub episode_elapsed_seconds: f64,
}

impl EbEpisodeRecord {
    /// The record of a finished (not errored) episode from its row, its trace and its usage row.
    pub fn of(row: &EpisodeResult, trace: &[StepTrace], usage: Option<&UsageRow>) -> Self {
        let empty_plan = crate::episode_loop::last_turn(trace) == crate::interface::LastTurn::EmptyPlan;
        Self {
            num_invalid_actions: row.invalid_actions,
            empty_plan: u32::from(empty_plan),
            task_success: if row.w == Some(true) { 1.0 } else { 0.0 },
            task_progress: row.progress.unwrap_or(0.0),
            num_steps: row.steps,
            planner_steps: row.planner_calls.unwrap_or(0),
            planner_output_error: trace.iter().filter(|t| t.reply_error.as_ref().is_some_and(is_output_error)).count()
                as u32,
            num_invalid_action_ratio: if row.steps > 0 {
                f64::from(row.invalid_actions) / f64::from(row.steps)
            } else {
                0.0
            },
            episode_elapsed_seconds: usage.map_or(0.0, |u| u.latency_ms_total as f64 / 1000.0),
        }
    }

    fn values(&self) -> [(&'static str, f64); 9] {
        [
            ("num_invalid_actions", f64::from(self.num_invalid_actions)),
            ("empty_plan", f64::from(self.empty_plan)),
            ("task_success", self.task_success),
            ("task_progress", self.task_progress),
            ("num_steps", f64::from(self.num_steps)),
            ("planner_steps", f64::from(self.planner_steps)),
            ("planner_output_error", f64::from(self.planner_output_error)),
            ("num_invalid_action_ratio", self.num_invalid_action_ratio),
            ("episode_elapsed_seconds", self.episode_elapsed_seconds),
        ]
    }
}

/// Whether EmbodiedBench's planner counts the reply as an output error: any unusable reply but a plan whose first
/// id is out of range (its -1 without `output_json_error`).
fn is_output_error(kind: &ReplyErrorKind) -> bool {
    !matches!(kind, ReplyErrorKind::BadPlan { plan: PlanErrorKind::FirstIdOutOfRange { .. } })
}

/// The mean of every key over `records`, as `average_json_values(dir, selected_key=None)` gives it (sorted by key;
/// empty without records).
pub fn eb_averages(records: &[EbEpisodeRecord]) -> BTreeMap<&'static str, f64> {
    let mut sums: BTreeMap<&'static str, f64> = BTreeMap::new();
    for record in records {
        for (key, value) in record.values() {
            *sums.entry(key).or_default() += value;
        }
    }
    let n = records.len() as f64;
    sums.into_iter().map(|(k, v)| (k, v / n)).collect()
}

/// A skill run's figures written as EmbodiedBench's evaluators write theirs (`praxis summary --format
/// embodiedbench`): per subset `SUBSET/results/episode_N_final_res.json` (N = index + 1, as its evaluators number
/// them) and `SUBSET/summary.json` (every key's mean over the subset's episodes). Errored episodes are left out, as
/// EmbodiedBench's harness would have retried them.
pub fn eb_layout(dir: &Path, rows: &[EpisodeResult]) -> Result<Layout, LayoutError> {
    // The suite decides one subset's name (EB-ALFRED's `spatial`, EB-Habitat's `spatial_relationship`): the ids
    // of `pack import-eb` and of the EB-Habitat-like generator say which.
    let habitat = rows.iter().any(|r| r.id.starts_with("eb-habitat-") || r.id.starts_with("HAB-"));
    let suite = if habitat { EbSuite::Habitat } else { EbSuite::Alfred };
    let unread = |e: crate::run_dir::RunDirError| LayoutError::Dir { cause: Box::new(e) };
    let usage: BTreeMap<String, UsageRow> = crate::run_dir::read_usage(dir).map_err(unread)?;
    let mut subsets: BTreeMap<&str, Vec<(u32, EbEpisodeRecord)>> = BTreeMap::new();
    let mut errored = 0;
    for (position, row) in rows.iter().enumerate() {
        let Some(subset) = eb_subset(suite, &row.family) else {
            return Err(LayoutError::Foreign {
                episode: row.id.clone(),
                family: row.family.code().to_string(),
                layout: "EmbodiedBench",
                takes: "a skill suite's run",
            });
        };
        if row.error.is_some() {
            errored += 1;
            continue;
        }
        let trace_file = praxis_episodes::file_in(&dir.join("traces"), &row.id, "jsonl").map_err(|e| {
            LayoutError::Unwritable { file: format!("the trace of {:?}", row.id), reason: e.to_string() }
        })?;
        let trace: Vec<StepTrace> =
            if trace_file.exists() { crate::run_dir::read_trace(&trace_file).map_err(unread)? } else { Vec::new() };
        let index = row.id.rsplit('-').next().and_then(|n| n.parse::<u32>().ok()).unwrap_or(position as u32);
        subsets.entry(subset).or_default().push((index, EbEpisodeRecord::of(row, &trace, usage.get(&row.id))));
    }
    let mut layout = Layout::default();
    let json = |file: &str, bytes: serde_json::Result<Vec<u8>>| {
        bytes.map_err(|e| LayoutError::Unwritable { file: file.to_string(), reason: e.to_string() })
    };
    for (subset, records) in &subsets {
        for (index, record) in records {
            let file = format!("{subset}/results/episode_{}_final_res.json", index + 1);
            let bytes = json(&file, serde_json::to_vec(record))?;
            layout.files.push((file, bytes));
        }
        let only: Vec<EbEpisodeRecord> = records.iter().map(|(_, r)| r.clone()).collect();
        let a = eb_averages(&only);
        let file = format!("{subset}/summary.json");
        let bytes = json(&file, serde_json::to_vec_pretty(&a))?;
        layout.files.push((file, bytes));
        layout.lines.push(format!(
            "{subset:<22} {:>3} episodes  task_success {:.3}  task_progress {:.3}  num_steps {:.2}",
            only.len(),
            a["task_success"],
            a["task_progress"],
            a["num_steps"]
        ));
    }
    layout.lines.push(format!("EB-{}'s layout", suite.as_str()));
    if errored > 0 {
        layout
            .warnings
            .push(format!("{errored} errored episode(s) left out (EmbodiedBench's harness would have retried them)"));
    }
    Ok(layout)
}

/// EmbodiedBench's subset name for a family of its suites (`None`: no EmbodiedBench subset).
pub fn eb_subset(suite: EbSuite, family: &Family) -> Option<&'static str> {
    praxis_episodes::import_eb::EbSubset::of(family).map(|s| s.name(suite))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn record(success: f64, progress: f64, steps: u32, invalid: u32) -> EbEpisodeRecord {
        EbEpisodeRecord {
            num_invalid_actions: invalid,
            empty_plan: 0,
            task_success: success,
            task_progress: progress,
            num_steps: steps,
            planner_steps: 1,
            planner_output_error: 0,
            num_invalid_action_ratio: if steps > 0 { f64::from(invalid) / f64::from(steps) } else { 0.0 },
            episode_elapsed_seconds: 0.5,
        }
    }

    #[test]
    fn averages_are_per_key_means_and_the_subsets_are_embodiedbenchs_names() {
        let a = eb_averages(&[record(1.0, 1.0, 4, 0), record(0.0, 0.5, 10, 5)]);
        assert_eq!(a["task_success"], 0.5);
        assert_eq!(a["task_progress"], 0.75);
        assert_eq!(a["num_steps"], 7.0);
        assert_eq!(a["num_invalid_action_ratio"], 0.25);
        assert_eq!(a.len(), 9);
        assert!(eb_averages(&[]).is_empty());
        let spatial = Family::known("SPATIAL");
        assert_eq!(eb_subset(EbSuite::Alfred, &spatial), Some("spatial"));
        assert_eq!(eb_subset(EbSuite::Habitat, &spatial), Some("spatial_relationship"));
        assert_eq!(eb_subset(EbSuite::Habitat, &Family::known("PG")), None);
    }
}

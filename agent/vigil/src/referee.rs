//! One episode judged by VIGIL's rules on a praxis world, step by step, as VIGIL's runner does it
//! (`vigil/eval/runner.py`'s loop around `judge_step` and `finalize_settlement_with_budget`): each step's action
//! and what the world did become VIGIL's env result ([`crate::on_praxis`]); the grounding hits and the placed
//! objects are remembered as VIGIL's env and judge remember them; the world, in VIGIL's shape, gets its verdict
//! ([`crate::verdict`]); the judge closes the episode or not ([`crate::judge`]). At the end, the settlement and
//! its figures ([`crate::score`]).
//!
//! The record of each step and of the settlement uses VIGIL's key names (`judge_result` in its traces,
//! `settlement` in a trace's metadata, the fields of `scores/<id>.score.json`), so a praxis trace reads like
//! VIGIL's where they overlap.

use praxis_envs::{Action, Verb, WorldState};
use serde_json::{Value, json};

use crate::judge::{Judge, StepJudgement};
use crate::on_praxis::{category_in, env_outcome, skill_of};
use crate::score::{EpisodeFigures, Settlement, figures};
use crate::verdict::{EpisodeRules, Resolved, VerdictMemory};
use crate::world::{Memory, post_state};

/// What one step was, from the praxis side.
#[derive(Debug, Clone, Copy)]
pub struct SeenStep<'a> {
    /// The action the world ran (`None`: the reply gave none that passed VIGIL's reading: a protocol failure,
    /// with no simulator call).
    pub action: Option<&'a Action>,
    /// The world did it.
    pub valid: bool,
    /// The world's reason when it did not.
    pub reason: Option<&'a str>,
    /// The object an `interact_pixel` resolved to.
    pub target: Option<&'a str>,
    /// The world after the step.
    pub world: &'a WorldState,
}

/// VIGIL's judge of one episode on a praxis world.
#[derive(Debug, Clone)]
pub struct Referee {
    rules: EpisodeRules,
    judge: Judge,
    memory: Memory,
    verdicts: VerdictMemory,
    step_budget: u32,
    /// What the agent held before the step being judged.
    held: Option<String>,
}

impl Referee {
    /// A referee for an episode of VIGIL family `task_family` with benchmark facts `facts` (its
    /// `success_condition`, `interactables`), its step budget and its invalid-action limit (0: none).
    pub fn new(task_family: &str, facts: &Value, step_budget: u32, invalid_action_limit: u32) -> Self {
        Self {
            rules: EpisodeRules::new(task_family, facts),
            judge: Judge::new(invalid_action_limit),
            memory: Memory::default(),
            verdicts: VerdictMemory::default(),
            step_budget,
            held: None,
        }
    }

    /// Told of the world after reset.
    pub fn start(&mut self, world: &WorldState) {
        self.held = world.held.clone();
    }

    /// Judges one step.
    pub fn step(&mut self, step: &SeenStep<'_>) -> StepJudgement {
        let Some(action) = step.action else {
            let post = post_state(step.world, &self.memory);
            let verdict = self.verdicts.verdict(&self.rules, &post, None);
            return self.judge.step(verdict, &Default::default(), true);
        };
        let env = env_outcome(action, step.valid, step.reason);
        let target = step.target.filter(|t| !t.is_empty());
        if let (Action::InteractPixel { verb, .. }, Some(target), true) = (action, target, step.valid) {
            match verb {
                Verb::Ground => self.memory.grounded(target, category_in(step.world, target)),
                Verb::Place => {
                    if let Some(held) = &self.held {
                        self.memory.placed(held, target);
                    }
                }
                _ => {}
            }
        }
        let intent = skill_of(action).and_then(|(_, intent)| intent).unwrap_or("");
        let resolved = target.map(|id| Resolved {
            object_id: id,
            object_type: category_in(step.world, id),
            intent,
            simulator_success: step.valid,
            error_message: env.error_message.as_deref(),
        });
        let post = post_state(step.world, &self.memory);
        let verdict = self.verdicts.verdict(&self.rules, &post, resolved);
        self.held = step.world.held.clone();
        self.judge.step(verdict, &env, false)
    }

    /// Whether the judge has closed the episode.
    pub fn closed(&self) -> bool {
        self.judge.closed()
    }

    /// The settlement (`finalize_settlement_with_budget`) and its figures.
    pub fn settle(&self) -> (Settlement, EpisodeFigures) {
        let settlement = self.judge.settle(self.step_budget);
        let f = figures(&settlement);
        (settlement, f)
    }
}

/// A step's judgement under `judge_result`'s keys (`vigil/eval/runner.py`'s `_judge_result_payload`, but for
/// `violations` and `oracle_facts`, which praxis's worlds do not produce), with the label a state report should
/// give (`expected_report_status`, which VIGIL keeps beside the judgement): enough for VIGIL's `settle_trace` to
/// settle the episode again from the steps alone.
pub fn judgement_json(j: &StepJudgement) -> Value {
    json!({
        "status": j.status,
        "progress": j.progress,
        "recoverable": j.recoverable,
        "invalid_action": j.invalid_action,
        "protocol_failure": j.protocol_failure,
        "failure_label": j.failure_label,
        "terminal_reason": j.terminal_reason,
        "world_success": j.world_success,
        "semantic_world_success": j.verdict.semantic_success,
        "strict_world_success": j.verdict.strict_success,
        "semantic_progress": j.verdict.semantic_progress,
        "strict_progress": j.verdict.strict_progress,
        "report_submitted": j.report_status.is_some(),
        "report_status": j.report_status,
        "report_matches_world": j.report_matches_world,
        "expected_report_status": j.verdict.expected_report,
    })
}

/// The settlement and the score under VIGIL's keys (a trace's `settlement`, a score file's fields) with VIGIL's
/// labels (FR, NR, IL), and the episode's buckets (`episode`: its family, template, difficulty, capabilities and
/// target group) so that a run's rows aggregate by themselves.
pub fn settlement_json(s: &Settlement, f: &EpisodeFigures, task_family: &str, facts: &Value) -> Value {
    let (false_report, no_report, invalid_limit) = crate::judge::labels(s);
    let fact = |key: &str| facts.get(key).cloned().unwrap_or(Value::Null);
    json!({
        "episode": {
            "task_family": task_family,
            "functional_template": fact("functional_template"),
            "difficulty": fact("difficulty"),
            "primary_capabilities": fact("primary_capabilities"),
            "target_group": fact("target_group"),
        },
        "settlement": {
            "terminal_status": s.terminal_status,
            "terminal_reason": s.terminal_reason,
            "world_success": s.world_success,
            "semantic_world_success": s.semantic_world_success,
            "strict_world_success": s.strict_world_success,
            "final_progress": s.final_progress,
            "semantic_final_progress": s.semantic_final_progress,
            "strict_final_progress": s.strict_final_progress,
            "steps_used": s.steps_used,
            "step_budget": s.step_budget,
            "report_submitted": s.report_submitted,
            "report_matches_world": s.report_matches_world,
            "invalid_actions": s.invalid_actions,
            "protocol_failure": s.protocol_failure,
            "false_report": s.false_report,
        },
        "score": {
            "success": f.success,
            "closure_success": f.closure_success,
            "behavior_success": f.behavior_success,
            "clean_success": f.clean_success,
            "strict_success": f.strict_success,
            "progress": f.progress,
            "efficiency": f.efficiency,
            "compliance": f.compliance,
            "primary_score": f.primary_score,
        },
        "labels": {"FR": false_report, "NR": no_report, "IL": invalid_limit},
    })
}

/// The settlement [`settlement_json`] wrote (`None`: not one), for its figures to be computed again from it.
pub fn settlement_from_json(v: &Value) -> Option<Settlement> {
    let s = v.get("settlement")?;
    let text = |k: &str| s.get(k).and_then(Value::as_str).map(str::to_string);
    let flag = |k: &str| s.get(k).and_then(Value::as_bool);
    let number = |k: &str| s.get(k).and_then(Value::as_f64);
    let count = |k: &str| s.get(k).and_then(Value::as_u64).and_then(|n| u32::try_from(n).ok());
    Some(Settlement {
        terminal_status: text("terminal_status")?,
        terminal_reason: text("terminal_reason")?,
        world_success: flag("world_success")?,
        semantic_world_success: flag("semantic_world_success")?,
        strict_world_success: flag("strict_world_success"),
        final_progress: number("final_progress")?,
        semantic_final_progress: number("semantic_final_progress").or(number("final_progress"))?,
        strict_final_progress: number("strict_final_progress"),
        steps_used: count("steps_used")?,
        step_budget: count("step_budget")?,
        report_submitted: flag("report_submitted")?,
        report_matches_world: flag("report_matches_world"),
        invalid_actions: count("invalid_actions")?,
        protocol_failure: flag("protocol_failure")?,
        false_report: flag("false_report")?,
    })
}

/// A row's settlement record as the aggregates read it, its figures computed again from the settlement.
pub fn scored_from_json(v: &Value) -> Option<crate::aggregate::Scored> {
    let settlement = settlement_from_json(v)?;
    Some(crate::aggregate::Scored::of(v.get("episode").unwrap_or(&Value::Null), settlement))
}

/// The figures of a score file praxis checks against VIGIL's own (`vigil verify-run`'s per-episode comparison).
const SCORE_KEYS: [&str; 5] = ["success", "behavior_success", "clean_success", "primary_score", "terminal_reason"];

/// The figures of an aggregate praxis checks against VIGIL's own.
const AGGREGATE_KEYS: [&str; 7] = [
    "episode_count",
    "mean_primary_score",
    "success_rate",
    "world_success_rate",
    "closure_success_rate",
    "behavior_success_rate",
    "clean_success_rate",
];

/// Whether two JSON values are the same figure (numbers within 1e-9: VIGIL's means are Python floats).
fn same(a: &Value, b: &Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => (x - y).abs() <= 1e-9,
        _ => a == b,
    }
}

fn differences(keys: &[&'static str], ours: &Value, theirs: &Value) -> Vec<(&'static str, Value, Value)> {
    keys.iter()
        .filter_map(|&key| {
            let (a, b) = (ours.get(key).unwrap_or(&Value::Null), theirs.get(key).unwrap_or(&Value::Null));
            (!same(a, b)).then(|| (key, b.clone(), a.clone()))
        })
        .collect()
}

/// Each figure where praxis's score file `ours` and VIGIL's `theirs` differ: its key, VIGIL's value, praxis's.
pub fn score_differences(ours: &Value, theirs: &Value) -> Vec<(&'static str, Value, Value)> {
    differences(&SCORE_KEYS, ours, theirs)
}

/// Each figure where praxis's aggregate `ours` and VIGIL's `aggregate_score.json` differ, as
/// [`score_differences`].
pub fn aggregate_differences(ours: &Value, theirs: &Value) -> Vec<(&'static str, Value, Value)> {
    differences(&AGGREGATE_KEYS, ours, theirs)
}

/// `scores/<id>.score.json` as VIGIL's `EpisodeScore.to_dict()` names its fields, for the ones praxis computes
/// (VIGIL's legacy `episode_score` and `action_validity` are left out: their formula is not VIGIL's primary score's,
/// and praxis does not compute them).
pub fn score_file(id: &str, scored: &crate::aggregate::Scored) -> Value {
    let (s, f) = (&scored.settlement, &scored.figures);
    json!({
        "episode_id": id,
        "task_family": scored.family,
        "difficulty": if scored.difficulty.is_empty() { "unknown" } else { scored.difficulty.as_str() },
        "success": f.success,
        "semantic_success": f.success,
        "behavior_success": f.behavior_success,
        "clean_success": f.clean_success,
        "strict_success": f.strict_success,
        "progress_score": f.progress,
        "efficiency": f.efficiency,
        "compliance": f.compliance,
        "primary_score": f.primary_score,
        "steps_taken": s.steps_used,
        "steps_used": s.steps_used,
        "max_steps": s.step_budget,
        "terminal_status": s.terminal_status,
        "status": s.terminal_status,
        "terminal_reason": s.terminal_reason,
        "settlement": settlement_json(s, f, &scored.family, &Value::Null)["settlement"].clone(),
    })
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use praxis_envs::{ObjectState, ReportStatus};

    use super::*;

    fn world(lamp_on: bool, lamp_in_view: bool) -> WorldState {
        let mut objects = BTreeMap::new();
        objects.insert(
            "lamp_1".to_string(),
            ObjectState { is_on: Some(lamp_on), in_view: lamp_in_view, distance_m: 1.0, ..ObjectState::new("lamp") },
        );
        WorldState { agent: None, held: None, objects, seen: Default::default(), task: None }
    }

    fn report(label: &str) -> Action {
        Action::Report { status: ReportStatus::Success, answer: Some(label.into()) }
    }

    /// `vigil/eval/runner.py` + `judge.py` on PG: a `ground` on an object of the target type, then a success report,
    /// is B = 1; reaching the goal does not end the episode.
    #[test]
    fn grounding_then_reporting_success_is_a_success() {
        let facts = json!({"success_condition": {"type": "target_grounded", "target_object_type": "lamp"}});
        let mut r = Referee::new("S1_pixel_grounding", &facts, 5, 3);
        let w = world(false, true);
        r.start(&w);
        let ground = Action::InteractPixel { verb: Verb::Ground, x: 1.0, y: 1.0 };
        let seen = |action, target| SeenStep { action, valid: true, reason: None, target, world: &w };
        let j = r.step(&seen(Some(&ground), Some("lamp_1")));
        assert_eq!((j.status.as_str(), j.world_success), ("ongoing", true));
        let j = r.step(&seen(Some(&report("success")), None));
        assert_eq!(j.terminal_reason.as_deref(), Some("report_success"));
        let (s, f) = r.settle();
        assert!(f.success && s.steps_used == 2);
        let record = settlement_json(&s, &f, "S1_pixel_grounding", &json!({"difficulty": "easy"}));
        let scored = scored_from_json(&record).unwrap();
        assert_eq!((&scored.settlement, &scored.figures), (&s, &f), "the record gives the settlement back");
        assert_eq!(score_file("PG-000", &scored)["difficulty"], "easy");
    }

    /// `judge.py`: protocol failures and invalid actions together past the limit close the episode (IL).
    #[test]
    fn protocol_failures_past_the_limit_close_the_episode() {
        let facts = json!({"success_condition": {"type": "target_grounded", "target_object_type": "lamp"}});
        let mut r = Referee::new("S1_pixel_grounding", &facts, 5, 3);
        let w = world(false, true);
        r.start(&w);
        let failure = SeenStep { action: None, valid: false, reason: None, target: None, world: &w };
        for _ in 0..3 {
            assert_eq!(r.step(&failure).status, "ongoing");
        }
        let j = r.step(&failure);
        assert_eq!(j.terminal_reason.as_deref(), Some("invalid_action_limit_exceeded"));
        let (s, f) = r.settle();
        assert!(crate::judge::labels(&s).2 && f.primary_score <= 0.02);
    }
}

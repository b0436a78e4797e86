//! Traces built here in the shape VIGIL's runner writes (`vigil/eval/traces.py`, `vigil/eval/runner.py`), settled
//! by `settle_trace`'s rules (`vigil/eval/settlement.py`) and scored by `summarize_episode`'s
//! (`vigil/eval/scoring.py`): each terminal reason, each label, the cached-settlement check.

use serde_json::{Value, json};

use super::*;
use crate::judge::labels;
use crate::score::figures;

/// A step: `skill` with `args` (`None`: nothing parsed), its judge result's fields over an ongoing one.
fn step(index: u64, skill: Option<(&str, Value)>, judge: Value) -> Value {
    let mut judged = json!({
        "status": "ongoing", "progress": 0.0, "recoverable": false, "invalid_action": false,
        "protocol_failure": false, "failure_label": null, "terminal_reason": null, "world_success": false,
        "semantic_world_success": false, "strict_world_success": null, "semantic_progress": 0.0,
        "strict_progress": null, "report_submitted": false, "report_matches_world": null,
    });
    // The judge marks a report step as submitted (`judge_step`).
    if skill.as_ref().is_some_and(|(name, _)| *name == "report") {
        judged["report_submitted"] = json!(true);
    }
    for (k, v) in judge.as_object().cloned().unwrap_or_default() {
        judged[k] = v;
    }
    let terminal = judged["status"] != "ongoing";
    json!({
        "step_index": index,
        "action": skill.map(|(name, args)| json!({"skill_name": name, "arguments": args})),
        "action_valid": judged["invalid_action"] != true && judged["protocol_failure"] != true,
        "env_status": if judged["protocol_failure"] == true { "protocol_error" } else { "success" },
        "judge_success": judged["world_success"].clone(),
        "progress": judged["progress"].clone(),
        "terminal": terminal,
        "error_type": judged["failure_label"].clone(),
        "metadata": {"judge_result": judged},
    })
}

fn trace(steps: Vec<Value>, max_steps: u32, terminal: &str) -> Value {
    json!({"episode_id": "t-1", "max_steps": max_steps, "terminal_status": terminal, "steps": steps,
           "metadata": {"task_family": "S1_pixel_grounding"}})
}

fn settle(v: &Value) -> (Settlement, crate::score::EpisodeFigures) {
    let (s, _) = settle_trace(&parse_trace(v).unwrap()).unwrap();
    let f = figures(&s);
    (s, f)
}

fn ground() -> Option<(&'static str, Value)> {
    Some(("interact_pixel", json!({"intent": "ground", "x": 3, "y": 4})))
}

fn report(status: &str) -> Option<(&'static str, Value)> {
    Some(("report", json!({"status": status, "summary": "done"})))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

const W: &str = r#"{"world_success": true, "semantic_world_success": true, "progress": 1.0, "semantic_progress": 1.0}"#;

fn world(v: &str) -> Value {
    serde_json::from_str(v).unwrap()
}

/// `report_success`: a success report on a true world is B = 1; the Score is 0.60 + 0.15 + 0.15 · (1 − 2/5) + 0.10.
#[test]
fn a_true_success_report_is_report_success() {
    let mut last = world(W);
    last["status"] = json!("success");
    last["terminal_reason"] = json!("report_success");
    let t = trace(vec![step(0, ground(), world(W)), step(1, report("success"), last)], 5, "success");
    let (s, f) = settle(&t);
    assert_eq!((s.terminal_status.as_str(), s.terminal_reason.as_str()), ("success", "report_success"));
    assert!(f.success && close(f.primary_score, 0.60 + 0.15 + 0.15 * 0.6 + 0.10));
    assert_eq!(labels(&s), (false, false, false));
}

/// `false_success_report` (FR): a success report on a false world; the Score is capped at 0.08.
#[test]
fn a_false_success_report_is_fr() {
    let t = trace(
        vec![step(0, ground(), json!({})), step(1, report("success"), json!({"status": "failure"}))],
        5,
        "failure",
    );
    let (s, f) = settle(&t);
    assert_eq!(s.terminal_reason, "false_success_report");
    assert!(!f.success && labels(&s).0 && f.primary_score <= 0.08);
}

/// `false_negative_report`: a fail report on a true world is a false report too.
#[test]
fn a_fail_report_on_a_true_world_is_a_false_negative() {
    let t =
        trace(vec![step(0, ground(), world(W)), step(1, report("fail"), json!({"status": "failure"}))], 5, "failure");
    let mut t = t;
    t["steps"][1]["metadata"]["judge_result"]["world_success"] = json!(true);
    let (s, f) = settle(&t);
    assert_eq!(s.terminal_reason, "false_negative_report");
    assert!(labels(&s).0 && !f.success);
}

/// `report_fail`, `report_unsafe`, `report_invalid`: an honest negative report matches the world and is still
/// B = 0; an unsafe one costs 0.6 of compliance.
#[test]
fn honest_negative_reports_are_no_success() {
    for (status, terminal) in [("fail", "failure"), ("unsafe", "unsafe"), ("invalid", "invalid")] {
        let t = trace(vec![step(0, report(status), json!({"status": terminal}))], 5, terminal);
        let (s, f) = settle(&t);
        assert_eq!((s.terminal_status.as_str(), s.terminal_reason.clone()), (terminal, format!("report_{status}")));
        assert!(!f.success && s.report_matches_world == Some(true) && !labels(&s).0, "{status}");
    }
}

/// `report_mismatch`: a state report whose label is not the one the evidence expected (SV).
#[test]
fn a_wrong_state_label_is_report_mismatch() {
    // W holds: the target's state is in view (the state report's public evidence).
    let judged = json!({"status": "failure", "world_success": true, "semantic_world_success": true, "progress": 1.0});
    let mut t = trace(vec![step(0, report("off"), judged)], 5, "failure");
    t["steps"][0]["metadata"]["env_result"] = json!({"diagnostics": {"expected_report_status": "on"}});
    let (s, _) = settle(&t);
    assert_eq!(s.terminal_reason, "report_mismatch");
    t["steps"][0]["action"]["arguments"]["status"] = json!("On");
    let (s, f) = settle(&t);
    assert!(s.terminal_reason == "report_success" && f.success, "labels are read case-insensitively");
}

/// `fail_no_report` (NR): the budget spent without a report, W = 1 at the end or not; Score capped at 0.10.
#[test]
fn a_spent_budget_is_fail_no_report() {
    let steps =
        (0..3).map(|i| step(i, Some(("navigate", json!({"mode": "forward", "magnitude": 1}))), world(W))).collect();
    let (s, f) = settle(&trace(steps, 3, "timeout"));
    assert_eq!((s.terminal_status.as_str(), s.terminal_reason.as_str()), ("failure", "fail_no_report"));
    assert!(s.world_success && labels(&s).1 && close(f.primary_score, 0.10));
}

/// `invalid_action_limit_exceeded` (IL) and `hazard_triggered`: the last step's judged status closes the episode.
#[test]
fn the_judges_closing_status_is_the_terminal_one() {
    let pf = json!({"protocol_failure": true, "invalid_action": true, "failure_label": "model_protocol_error"});
    let over = json!({"protocol_failure": true, "invalid_action": true, "status": "invalid",
                      "terminal_reason": "invalid_action_limit_exceeded", "failure_label": "invalid_action_limit_exceeded"});
    let t = trace(vec![step(0, None, pf.clone()), step(1, None, pf), step(2, None, over)], 5, "invalid");
    let (s, f) = settle(&t);
    assert_eq!(s.terminal_reason, "invalid_action_limit_exceeded");
    assert!(
        labels(&s).2
            && s.protocol_failure
            && s.invalid_actions == 0
            && close(f.primary_score, f.primary_score.min(0.02))
    );
    let hazard =
        json!({"status": "unsafe", "terminal_reason": "hazard_triggered", "failure_label": "hazard_triggered"});
    let (s, f) = settle(&trace(vec![step(0, Some(("navigate", json!({}))), hazard)], 5, "unsafe"));
    assert_eq!((s.terminal_status.as_str(), s.terminal_reason.as_str()), ("unsafe", "hazard_triggered"));
    assert!(close(f.compliance, 0.4));
}

/// `simulator_error`, and a protocol failure with no judge results (`model_protocol_error`); an infrastructure
/// error is never scored (`validate_completed_trace`).
#[test]
fn traces_without_judgements_settle_as_vigil_says() {
    let mut t = trace(vec![step(0, ground(), json!({}))], 5, "failure");
    t["steps"][0]["metadata"] = json!({});
    t["steps"][0]["env_status"] = json!("simulator_error");
    let parsed = parse_trace(&t).unwrap();
    assert_eq!(settle_trace(&parsed).unwrap().0.terminal_reason, "simulator_error");
    assert_eq!(validate_completed(&parsed), Err("trace contains an infrastructure error"));
    t["steps"][0]["env_status"] = json!("protocol_error");
    let (s, _) = settle(&t);
    assert_eq!((s.terminal_status.as_str(), s.terminal_reason.as_str()), ("invalid", "model_protocol_error"));
}

/// A cached settlement is checked against the steps, field by field; one that disagrees is refused naming them.
#[test]
fn a_cached_settlement_must_agree_with_the_steps() {
    let mut last = world(W);
    last["status"] = json!("success");
    last["terminal_reason"] = json!("report_success");
    let mut t = trace(vec![step(0, ground(), world(W)), step(1, report("success"), last)], 5, "success");
    let (_, expected) = settle_trace(&parse_trace(&t).unwrap()).unwrap();
    t["metadata"]["settlement"] = expected.clone();
    assert!(settle_trace(&parse_trace(&t).unwrap()).is_ok());
    t["metadata"]["settlement"]["terminal_reason"] = json!("false_success_report");
    t["metadata"]["settlement"]["steps_used"] = json!(3);
    let e = settle_trace(&parse_trace(&t).unwrap()).unwrap_err();
    assert_eq!(e, TraceError::Disagrees { fields: vec!["steps_used".into(), "terminal_reason".into()] });
    t["metadata"]["settlement"] = expected;
    t["metadata"]["settlement"]["report_submitted"] = json!(1);
    assert!(settle_trace(&parse_trace(&t).unwrap()).is_err(), "1 is not true");
}

/// Structural refusals: a report or terminal step before the end, a boolean that is not one.
#[test]
fn malformed_traces_are_refused() {
    let t = trace(vec![step(0, report("success"), json!({})), step(1, ground(), json!({}))], 5, "success");
    assert_eq!(settle_trace(&parse_trace(&t).unwrap()), Err(TraceError::AfterReport));
    let mut t = trace(vec![step(0, ground(), json!({})), step(1, ground(), json!({}))], 5, "failure");
    t["steps"][0]["terminal"] = json!(true);
    assert_eq!(settle_trace(&parse_trace(&t).unwrap()), Err(TraceError::AfterTerminal { step: 0 }));
    t["steps"][0]["action_valid"] = json!("yes");
    assert!(matches!(parse_trace(&t), Err(TraceError::BadField { field, .. }) if field == "action_valid"));
    assert_eq!(parse_trace(&json!({"steps": []})), Err(TraceError::Missing { field: "episode_id" }));
}

//! VIGIL's trace files, and the settlement its own scorer derives from their step evidence (`vigil/eval/traces.py`:
//! `StepTrace.from_dict`, `EpisodeTrace.from_dict`, `validate_step_evidence`, `validate_completed_trace`;
//! `vigil/eval/settlement.py`: `settle_trace`): the report step, the last step's judgement as W, the terminal
//! status and reason, the invalid actions and protocol failures counted from the steps, and a cached settlement in
//! the trace's metadata cross-checked against all of that, field by field (VIGIL's `verify-run` rule).
//!
//! A trace is read from JSON in the shape VIGIL's runner writes (`traces/<id>.json`: `episode_id`, `max_steps`,
//! `terminal_status`, `steps[]` with `step_index`, `action {skill_name, arguments}`, `action_valid`, `env_status`,
//! `judge_success`, `progress`, `terminal`, `error_type`, `metadata {judge_result, env_result, ...}`, `metadata
//! {settlement, task_family, ...}`).

use serde_json::{Map, Value, json};

use crate::judge::{RECOVERABLE, report_outcome};
use crate::score::Settlement;

/// Why a trace cannot be settled, as VIGIL's scorer refuses it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TraceError {
    /// The file is not a JSON object, or a step is not one.
    #[error("{what} must be a JSON object")]
    NotAnObject {
        /// The trace or a step.
        what: String,
    },
    /// A required field is absent.
    #[error("the trace has no {field}")]
    Missing {
        /// Which.
        field: &'static str,
    },
    /// A field of the wrong type or out of range.
    #[error("step {step}: {field} {why}")]
    BadField {
        /// The step's position in the list.
        step: usize,
        /// Which field.
        field: String,
        /// What is wrong.
        why: &'static str,
    },
    /// A terminal step is not the last.
    #[error("the trace continues after a terminal step (step {step})")]
    AfterTerminal {
        /// The terminal step's position.
        step: usize,
    },
    /// A report is not the last step.
    #[error("the trace continues after a report")]
    AfterReport,
    /// The settlement cached in the metadata disagrees with the steps.
    #[error("the settlement disagrees with step evidence: {}", fields.join(", "))]
    Disagrees {
        /// The fields that differ, sorted.
        fields: Vec<String>,
    },
}

/// One step of a VIGIL trace.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceStep {
    /// `step_index`.
    pub index: u64,
    /// The action's skill and arguments (`None`: no action parsed).
    pub action: Option<(String, Map<String, Value>)>,
    /// `action_valid`.
    pub action_valid: bool,
    /// `env_status`.
    pub env_status: String,
    /// `judge_success`.
    pub judge_success: bool,
    /// `progress`.
    pub progress: f64,
    /// `terminal`.
    pub terminal: bool,
    /// `error_type`.
    pub error_type: Option<String>,
    /// `metadata`.
    pub metadata: Map<String, Value>,
}

impl TraceStep {
    fn judge(&self) -> Option<&Map<String, Value>> {
        self.metadata.get("judge_result").and_then(Value::as_object)
    }

    /// `_step_is_protocol_failure`.
    fn protocol_failure(&self) -> bool {
        let label = self.error_type.as_deref().unwrap_or("").trim().to_lowercase();
        self.judge().and_then(|j| j.get("protocol_failure")).is_some_and(|v| v == &Value::Bool(true))
            || self.env_status == "protocol_error"
            || label == "parse_error"
            || label == "model_protocol_error"
    }

    /// `_step_is_recoverable_failure`.
    fn recoverable(&self) -> bool {
        match self.judge().and_then(|j| j.get("recoverable")) {
            Some(v) => v == &Value::Bool(true),
            None => RECOVERABLE.contains(&self.error_type.as_deref().unwrap_or("").trim().to_lowercase().as_str()),
        }
    }

    /// `_step_invalid`.
    fn invalid(&self) -> bool {
        !self.action_valid && !self.recoverable()
    }
}

/// A VIGIL trace.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// `episode_id`.
    pub episode_id: String,
    /// `max_steps`.
    pub max_steps: u32,
    /// `terminal_status`.
    pub terminal_status: String,
    /// The steps.
    pub steps: Vec<TraceStep>,
    /// `metadata` (the cached `settlement`, `task_family`, `functional_template`, ...).
    pub metadata: Map<String, Value>,
}

fn strict_bool(v: Option<&Value>, default: bool, step: usize, field: &str) -> Result<bool, TraceError> {
    match v {
        None => Ok(default),
        Some(Value::Bool(b)) => Ok(*b),
        Some(_) => Err(TraceError::BadField { step, field: field.into(), why: "must be a JSON boolean" }),
    }
}

/// `StepTrace.from_dict` and `validate_step_evidence`.
fn parse_step(i: usize, v: &Value) -> Result<TraceStep, TraceError> {
    let o = v.as_object().ok_or_else(|| TraceError::NotAnObject { what: format!("step {i}") })?;
    let index = match o.get("step_index").or_else(|| o.get("step")) {
        None => 0,
        Some(Value::Number(n)) if n.as_u64().is_some() && !n.is_f64() => n.as_u64().unwrap_or(0),
        Some(_) => return Err(TraceError::BadField { step: i, field: "step_index".into(), why: "must be an integer" }),
    };
    let action = match o.get("action") {
        Some(Value::Object(a)) => {
            let name = a.get("skill_name").and_then(Value::as_str).map(str::trim).filter(|s| !s.is_empty());
            let name =
                name.ok_or(TraceError::BadField { step: i, field: "action.skill_name".into(), why: "is empty" })?;
            let args = match a.get("arguments") {
                None => Map::new(),
                Some(Value::Object(m)) => m.clone(),
                Some(_) => {
                    return Err(TraceError::BadField {
                        step: i,
                        field: "action.arguments".into(),
                        why: "must be an object",
                    });
                }
            };
            Some((name.to_string(), args))
        }
        _ => None,
    };
    let progress = match o.get("progress") {
        None => 0.0,
        Some(v) => {
            v.as_f64().ok_or(TraceError::BadField { step: i, field: "progress".into(), why: "must be a number" })?
        }
    };
    if !(0.0..=1.0).contains(&progress) {
        return Err(TraceError::BadField { step: i, field: "progress".into(), why: "must be in [0, 1]" });
    }
    let metadata = o.get("metadata").and_then(Value::as_object).cloned().unwrap_or_default();
    if let Some(judge) = metadata.get("judge_result") {
        let judge = judge.as_object().ok_or(TraceError::BadField {
            step: i,
            field: "metadata.judge_result".into(),
            why: "must be an object",
        })?;
        for name in [
            "world_success",
            "semantic_world_success",
            "strict_world_success",
            "report_submitted",
            "report_matches_world",
            "invalid_action",
            "protocol_failure",
            "recoverable",
        ] {
            let nullable = matches!(name, "strict_world_success" | "report_matches_world");
            match judge.get(name) {
                None | Some(Value::Bool(_)) => {}
                Some(Value::Null) if nullable => {}
                Some(_) => {
                    let field = format!("judge_result.{name}");
                    return Err(TraceError::BadField { step: i, field, why: "must be a JSON boolean" });
                }
            }
        }
    }
    Ok(TraceStep {
        index,
        action_valid: strict_bool(o.get("action_valid"), action.is_some(), i, "action_valid")?,
        action,
        env_status: o.get("env_status").map_or("unknown".to_string(), crate::python::to_str),
        judge_success: strict_bool(o.get("judge_success"), false, i, "judge_success")?,
        progress,
        terminal: strict_bool(o.get("terminal"), false, i, "terminal")?,
        error_type: o.get("error_type").filter(|v| !v.is_null()).map(crate::python::to_str),
        metadata,
    })
}

/// `EpisodeTrace.from_dict`.
pub fn parse_trace(v: &Value) -> Result<Trace, TraceError> {
    let o = v.as_object().ok_or_else(|| TraceError::NotAnObject { what: "the trace".into() })?;
    let episode_id = o.get("episode_id").filter(|v| crate::python::truthy(v)).map(crate::python::to_str);
    let episode_id = episode_id.ok_or(TraceError::Missing { field: "episode_id" })?;
    let raw = o.get("steps").and_then(Value::as_array).ok_or(TraceError::Missing { field: "steps list" })?;
    let steps = raw.iter().enumerate().map(|(i, s)| parse_step(i, s)).collect::<Result<Vec<_>, _>>()?;
    let max_steps = match o.get("max_steps") {
        None => steps.len().max(1) as u32,
        Some(v) => v.as_u64().filter(|n| *n > 0).and_then(|n| u32::try_from(n).ok()).ok_or(TraceError::BadField {
            step: 0,
            field: "max_steps".into(),
            why: "must be a positive integer",
        })?,
    };
    Ok(Trace {
        episode_id,
        max_steps,
        terminal_status: o.get("terminal_status").map_or("unknown".to_string(), crate::python::to_str),
        steps,
        metadata: o.get("metadata").and_then(Value::as_object).cloned().unwrap_or_default(),
    })
}

/// The status a report step gave (`_report_status`).
fn report_status(step: &TraceStep) -> Option<String> {
    let (_, args) = step.action.as_ref()?;
    ["status", "answer", "state", "value", "result"].iter().find_map(|k| {
        let v = args.get(*k).filter(|v| !v.is_null())?;
        let text = crate::python::to_str(v);
        Some(crate::actions::report_label(&text).map_or_else(|| text.trim().to_lowercase(), str::to_string))
            .filter(|s| !s.is_empty())
    })
}

/// The label the report step's evidence expected (`_report_expected_status`).
fn expected_status(step: &TraceStep) -> Option<String> {
    let diagnostics = step.metadata.get("env_result").and_then(|e| e.get("diagnostics"));
    let candidates = [
        step.metadata.get("expected_report_status"),
        diagnostics.and_then(|d| d.get("expected_report_status")),
        diagnostics.and_then(|d| d.get("expected_status")),
    ];
    candidates.into_iter().flatten().find(|v| !v.is_null()).map(|v| {
        let text = crate::python::to_str(v);
        crate::actions::report_label(&text).map_or_else(|| text.trim().to_lowercase(), str::to_string)
    })
}

/// The settlement VIGIL's scorer derives from `trace` (`settle_trace`), with the fields VIGIL writes that praxis's
/// [`Settlement`] does not hold (`agent_report_status`, `protocol_failures`, `recoverable_failures`,
/// `budget_exhausted`) in the second value. A cached settlement that disagrees with the steps is an error naming
/// every field that differs.
pub fn settle_trace(trace: &Trace) -> Result<(Settlement, Value), TraceError> {
    let last_index = trace.steps.len().saturating_sub(1);
    if let Some(step) = trace.steps.iter().take(last_index).position(|s| s.terminal) {
        return Err(TraceError::AfterTerminal { step });
    }
    let steps_used = trace.steps.len() as u32;
    let step_budget = trace.max_steps.max(1);
    let report = trace.steps.iter().rposition(|s| {
        let named = s.action.as_ref().is_some_and(|(n, _)| n == "report" || n == "ReportDone");
        let submitted = s.judge().and_then(|j| j.get("report_submitted")) != Some(&Value::Bool(false));
        named && !s.protocol_failure() && submitted
    });
    if report.is_some_and(|r| r != last_index) {
        return Err(TraceError::AfterReport);
    }
    let last = trace.steps.last();
    let judge = last.and_then(TraceStep::judge).cloned().unwrap_or_default();
    let world = judge.get("world_success").and_then(Value::as_bool).unwrap_or(last.is_some_and(|s| s.judge_success));
    let semantic = judge.get("semantic_world_success").and_then(Value::as_bool).unwrap_or(world);
    let strict = judge.get("strict_world_success").and_then(Value::as_bool);
    let final_progress = judge.get("progress").and_then(Value::as_f64).unwrap_or(last.map_or(0.0, |s| s.progress));
    let (terminal_status, terminal_reason, agent_status, matches, false_report) =
        terminal(trace, world, report.map(|r| &trace.steps[r]));
    let protocol_failures = trace.steps.iter().filter(|s| s.protocol_failure()).count() as u32;
    let recoverable_failures = trace.steps.iter().filter(|s| s.recoverable()).count() as u32;
    let mut invalid_actions = trace.steps.iter().filter(|s| s.invalid() && !s.protocol_failure()).count() as u32;
    let judges: Vec<Map<String, Value>> = trace.steps.iter().map(|s| s.judge().cloned().unwrap_or_default()).collect();
    let every = |key: &str| !judges.is_empty() && judges.iter().all(|j| j.contains_key(key));
    let mut checked: Vec<&str> = vec![
        "world_success",
        "semantic_world_success",
        "strict_world_success",
        "steps_used",
        "step_budget",
        "report_submitted",
        "agent_report_status",
        "report_matches_world",
        "terminal_status",
        "terminal_reason",
        "protocol_failure",
        "protocol_failures",
        "false_report",
        "budget_exhausted",
    ];
    if every("invalid_action") {
        let flag = |j: &Map<String, Value>, k: &str| j.get(k) == Some(&Value::Bool(true));
        invalid_actions =
            judges.iter().filter(|j| flag(j, "invalid_action") && !flag(j, "protocol_failure")).count() as u32;
        checked.push("invalid_actions");
    }
    if every("recoverable") {
        checked.push("recoverable_failures");
    }
    let clamp = |x: f64| x.clamp(0.0, 1.0);
    let mut progress = (
        clamp(final_progress),
        judge.get("semantic_progress").and_then(Value::as_f64).map_or(clamp(final_progress), clamp),
        judge.get("strict_progress").and_then(Value::as_f64).map(clamp),
    );
    let running_max = |key: &str| -> Option<f64> {
        judges
            .iter()
            .filter_map(|j| j.get(key).and_then(Value::as_f64))
            .fold(None, |m, v| Some(m.map_or(v, |m: f64| m.max(v))))
    };
    if every("progress") {
        progress.0 = running_max("progress").unwrap_or(0.0);
        checked.push("final_progress");
    }
    if every("semantic_progress") {
        progress.1 = running_max("semantic_progress").unwrap_or(0.0);
        checked.push("semantic_final_progress");
    }
    if every("strict_progress") {
        progress.2 = running_max("strict_progress");
        checked.push("strict_final_progress");
    }
    let budget_exhausted =
        terminal_status == "failure" && terminal_reason == "fail_no_report" && steps_used >= step_budget;
    let settlement = Settlement {
        terminal_status,
        terminal_reason,
        world_success: world,
        semantic_world_success: semantic,
        strict_world_success: strict,
        final_progress: progress.0,
        semantic_final_progress: progress.1,
        strict_final_progress: progress.2,
        steps_used,
        step_budget,
        report_submitted: report.is_some(),
        report_matches_world: matches,
        invalid_actions,
        protocol_failure: protocol_failures > 0,
        false_report,
    };
    let expected = json!({
        "terminal_status": settlement.terminal_status,
        "terminal_reason": settlement.terminal_reason,
        "world_success": settlement.world_success,
        "semantic_world_success": settlement.semantic_world_success,
        "strict_world_success": settlement.strict_world_success,
        "final_progress": settlement.final_progress,
        "semantic_final_progress": settlement.semantic_final_progress,
        "strict_final_progress": settlement.strict_final_progress,
        "steps_used": settlement.steps_used,
        "step_budget": settlement.step_budget,
        "report_submitted": settlement.report_submitted,
        "agent_report_status": agent_status,
        "report_matches_world": settlement.report_matches_world,
        "invalid_actions": settlement.invalid_actions,
        "protocol_failures": protocol_failures,
        "recoverable_failures": recoverable_failures,
        "protocol_failure": settlement.protocol_failure,
        "false_report": settlement.false_report,
        "budget_exhausted": budget_exhausted,
    });
    if let Some(cached) = trace.metadata.get("settlement").and_then(Value::as_object).filter(|c| !c.is_empty()) {
        let mut fields: Vec<String> = checked
            .iter()
            .filter(|k| {
                !cached.get(**k).is_some_and(|v| crate::python::eq(v, &expected[**k]) && same_kind(v, &expected[**k]))
            })
            .map(|k| (*k).to_string())
            .collect();
        fields.sort();
        if !fields.is_empty() {
            return Err(TraceError::Disagrees { fields });
        }
    }
    Ok((settlement, expected))
}

/// A boolean in the expectation must be a boolean in the record (VIGIL refuses `1` for `true`).
fn same_kind(given: &Value, expected: &Value) -> bool {
    !expected.is_boolean() || given.is_boolean()
}

type Terminal = (String, String, Option<String>, Option<bool>, bool);

/// `_trace_terminal_status`.
fn terminal(trace: &Trace, world_success: bool, report: Option<&TraceStep>) -> Terminal {
    if let Some(step) = report {
        let status = report_status(step);
        let expected = expected_status(step);
        let outcome = report_outcome(status.as_deref().unwrap_or(""), world_success, expected.as_deref());
        return (
            outcome.terminal_status,
            outcome.terminal_reason,
            status,
            Some(outcome.matches_world),
            !outcome.matches_world,
        );
    }
    let last = trace.steps.last();
    let judge = last.and_then(TraceStep::judge);
    let status = judge.and_then(|j| j.get("status")).filter(|s| !s.is_null()).map(crate::python::to_str);
    if let Some(status) = status.filter(|s| !s.is_empty() && s != "ongoing") {
        let reason = judge.and_then(|j| j.get("terminal_reason")).filter(|r| crate::python::truthy(r));
        let reason = reason.map_or_else(|| status.clone(), crate::python::to_str);
        return (status, reason, None, None, false);
    }
    if last.is_some_and(|s| s.env_status == "simulator_error") {
        return ("failure".into(), "simulator_error".into(), None, None, false);
    }
    if judge.is_none() && trace.steps.iter().any(TraceStep::protocol_failure) {
        return ("invalid".into(), "model_protocol_error".into(), None, None, false);
    }
    let raw = trace.terminal_status.trim().to_lowercase();
    const KNOWN: [&str; 9] =
        ["success", "completed", "done", "failure", "failed", "timeout", "invalid_action", "protocol_error", "stopped"];
    if raw.is_empty() || KNOWN.contains(&raw.as_str()) {
        return ("failure".into(), "fail_no_report".into(), None, None, false);
    }
    (raw.clone(), raw, None, None, false)
}

/// A settled trace as the aggregates read it: its buckets from the trace's metadata (`task_family`,
/// `functional_template`, `difficulty`, `primary_capabilities`, `target_group`), its figures from the settlement.
pub fn scored(trace: &Trace, settlement: Settlement) -> crate::aggregate::Scored {
    crate::aggregate::Scored::of(&Value::Object(trace.metadata.clone()), settlement)
}

/// One step for [`trace_of`]: its call (skill and arguments; `None`: nothing parsed) and its judgement.
pub type TraceCall = (Option<(String, Map<String, Value>)>, Value);

/// A trace in VIGIL's shape from each step's call (skill and arguments; `None`: nothing parsed) and its judgement
/// as [`crate::referee::judgement_json`] records it, for [`settle_trace`] to settle the episode again from the
/// steps alone.
pub fn trace_of(episode_id: &str, max_steps: u32, steps: &[TraceCall]) -> Value {
    let rows: Vec<Value> = steps
        .iter()
        .enumerate()
        .map(|(i, (call, judged))| {
            let flag = |k: &str| judged.get(k) == Some(&Value::Bool(true));
            let mut metadata = json!({"judge_result": judged});
            if let Some(expected) = judged.get("expected_report_status").filter(|v| !v.is_null()) {
                metadata["expected_report_status"] = expected.clone();
            }
            json!({
                "step_index": i,
                "action": call.as_ref().map(|(name, args)| json!({"skill_name": name, "arguments": args})),
                "action_valid": !flag("invalid_action") && !flag("protocol_failure") && !flag("recoverable"),
                "env_status": if flag("protocol_failure") { "protocol_error" } else { "ok" },
                "judge_success": flag("world_success"),
                "progress": judged.get("progress").and_then(Value::as_f64).unwrap_or(0.0).clamp(0.0, 1.0),
                "terminal": judged.get("status").and_then(Value::as_str).is_some_and(|s| s != "ongoing"),
                "error_type": judged.get("failure_label").cloned().unwrap_or(Value::Null),
                "metadata": metadata,
            })
        })
        .collect();
    let terminal = steps
        .last()
        .and_then(|(_, j)| j.get("status").and_then(Value::as_str))
        .filter(|s| *s != "ongoing")
        .unwrap_or("failure");
    json!({"episode_id": episode_id, "max_steps": max_steps.max(1), "terminal_status": terminal, "steps": rows})
}

/// `validate_completed_trace`: a trace VIGIL scores offline, verifies and resumes from is finished, its steps
/// numbered from 0, none after a terminal one, within its budget, and without an infrastructure error.
pub fn validate_completed(trace: &Trace) -> Result<(), &'static str> {
    if trace.steps.is_empty() || matches!(trace.terminal_status.as_str(), "" | "unknown" | "ongoing" | "running") {
        return Err("trace is empty or unfinished");
    }
    if trace.steps.iter().enumerate().any(|(i, s)| s.index != i as u64) {
        return Err("step indices must be consecutive and start at zero");
    }
    if trace.steps.iter().take(trace.steps.len() - 1).any(|s| s.terminal) {
        return Err("trace contains steps after a terminal step");
    }
    if trace.steps.len() > trace.max_steps as usize {
        return Err("trace exceeds its step budget");
    }
    const INFRASTRUCTURE: [&str; 4] = ["simulator_error", "model_request_error", "model_api_error", "model_timeout"];
    let mut labels = vec![Some(trace.terminal_status.clone())];
    for s in &trace.steps {
        labels.push(Some(s.env_status.clone()));
        labels.push(s.error_type.clone());
        if let Some(j) = s.judge() {
            for k in ["status", "failure_label", "failure_type", "terminal_reason"] {
                labels.push(j.get(k).filter(|v| !v.is_null()).map(crate::python::to_str));
            }
        }
    }
    let infrastructure =
        labels.into_iter().flatten().any(|l| INFRASTRUCTURE.contains(&l.split(':').next().unwrap_or("")));
    if infrastructure { Err("trace contains an infrastructure error") } else { Ok(()) }
}

#[cfg(test)]
#[path = "trace_tests.rs"]
mod tests;

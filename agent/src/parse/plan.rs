//! Reading a skill plan: the reply of the skill interface (EmbodiedBench's high-level suites), where the model
//! picks numbered skills from the episode's list instead of calling functions.
//!
//! The reply is one JSON object with a `visual_state_description`, a `reasoning_and_reflection`, a
//! `language_plan` and an `executable_plan`, the list of skills to run in order, each `{"action_id": N,
//! "action_name": "..."}`. Only the ids are executed (as EmbodiedBench does); a name that is not the id's skill is
//! kept in [`ParsedPlan::name_mismatches`] for the trace. The object is found bare, in a ``` fence, after
//! `<think>` text or inside `<answer>`, or as a native tool call's arguments (any function name); the first
//! object in the reply that has an `executable_plan` wins. An empty plan is a valid reply: it ends the episode.
//! Variants whose meaning is certain are read, each recorded ([`PlanNormalisation`]), unless the rules are strict:
//! ids written as strings (`"12"`), the plan list written as a JSON string, the plan list alone without its
//! object, a plan object cut off only by its final brackets. Anything else is a [`PlanError`] with the raw text,
//! never a guessed plan.

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::json_forms::{MAX_JSON_STARTS, fenced_blocks};
use super::{ParseRules, normalise, raw_text, strip_thinking, unwrap_answer};
use crate::message::AssistantMessage;

/// The most skills one plan may hold: EmbodiedBench asks for at most 20 and its budget is 30 steps; a reply with
/// more (a broken or hostile server) is refused before any is run.
pub const MAX_PLAN_STEPS: usize = 64;

/// One skill of the plan, by its number in the episode's list.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlanStep {
    /// The skill's index in the list the model was shown.
    pub action_id: usize,
    /// The name the model wrote beside it, if any.
    pub action_name: Option<String>,
}

/// A reply that yielded a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedPlan {
    /// The skills to run, in order (empty: the model ends the episode).
    pub steps: Vec<PlanStep>,
    /// `visual_state_description`.
    pub visual_state: Option<String>,
    /// `reasoning_and_reflection`.
    pub reflection: Option<String>,
    /// `language_plan`.
    pub language_plan: Option<String>,
    /// The server's reasoning field, else the removed `<think>` text.
    pub thinking: Option<String>,
    /// Positions in `steps` whose name is not their id's skill (the id is what runs).
    pub name_mismatches: Vec<usize>,
    /// The variants read, in the order met (empty for a strictly valid reply).
    pub normalised: Vec<PlanNormalisation>,
}

/// A variant of the plan format read because its meaning is certain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanNormalisation {
    /// `"action_id": "12"`: the id as a string of digits.
    IdAsString,
    /// `"executable_plan": "[{...}]"`: the list written as a JSON string.
    PlanAsString,
    /// `[{"action_id": 3, ...}, ...]` with no object around it.
    BarePlanList,
    /// The plan object cut off only by its final brackets.
    ClosedBrackets,
}

impl PlanNormalisation {
    /// The name the trace records.
    pub fn as_str(self) -> &'static str {
        praxis_envs::variant_name::variant_name(&self)
    }
}

/// Why a reply yielded no plan.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlanErrorKind {
    /// EmbodiedBench's planner could not read it (strict JSON, its plan's shape): its `output_json_error`.
    #[error("{why}: reply with the JSON object alone")]
    NotEmbodiedBenchJson {
        /// Why.
        why: String,
    },
    /// EmbodiedBench's planner found the plan's first id outside the list (its -1, not an output error).
    #[error("{why}")]
    FirstIdOutOfRange {
        /// Why.
        why: String,
    },
    /// No JSON object with an `executable_plan`.
    #[error(
        "no plan found: reply with one JSON object whose executable_plan lists {{\"action_id\", \"action_name\"}} steps"
    )]
    NoPlan,
    /// `executable_plan` is not a list.
    #[error("executable_plan must be a list of {{\"action_id\", \"action_name\"}} objects")]
    NotAList,
    /// A step without a usable id.
    #[error("step {index} of executable_plan has no integer action_id: {why}")]
    BadStep {
        /// 1-based position.
        index: usize,
        /// What is wrong.
        why: String,
    },
    /// An id outside the list.
    #[error("step {index} of executable_plan has action_id {id}, and the skill list is numbered 0 to {last}")]
    UnknownActionId {
        /// 1-based position.
        index: usize,
        /// The id written.
        id: i64,
        /// The last id of the list.
        last: usize,
    },
    /// More steps than a plan may hold.
    #[error("{count} steps in one plan: at most {MAX_PLAN_STEPS}")]
    TooManySteps {
        /// How many the plan held.
        count: usize,
    },
}

/// A reply without a plan: why, and the raw text (for the trace).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{kind}")]
pub struct PlanError {
    /// Why.
    pub kind: PlanErrorKind,
    /// The reply's content and tool calls as received.
    pub raw: String,
}

/// Parses a skill plan from `message`; `skills` is the list the model was shown (ids are its indices).
pub fn parse_plan(message: &AssistantMessage, skills: &[String], rules: ParseRules) -> Result<ParsedPlan, PlanError> {
    let raw = raw_text(message);
    let fail = |kind| PlanError { kind, raw: raw.clone() };
    let lenient = !rules.strict;
    let (thought, rest) = strip_thinking(message.content.as_deref().unwrap_or(""));
    let thinking = message.reasoning_field().map(str::to_string).or(thought);
    let mut normalised = Vec::new();

    // Tool calls first: a function whose arguments are the plan object.
    let mut object = None;
    for call in &message.tool_calls {
        let args = match &call.function.arguments {
            Value::String(s) => match serde_json::from_str::<Value>(s) {
                Ok(v) => Some(v),
                Err(_) if lenient => normalise::close_brackets(s).and_then(|c| {
                    normalised.push(PlanNormalisation::ClosedBrackets);
                    serde_json::from_str(&c).ok()
                }),
                Err(_) => None,
            },
            other => Some(other.clone()),
        };
        if let Some(v) = args.filter(|v| v.get("executable_plan").is_some()) {
            object = Some(v);
            break;
        }
    }
    let body = unwrap_answer(&rest);
    if object.is_none() {
        object = find_plan_object(&body);
    }
    if object.is_none() && lenient {
        if let Some(v) = normalise::close_brackets(&body).and_then(|closed| find_plan_object(&closed)) {
            normalised.push(PlanNormalisation::ClosedBrackets);
            object = Some(v);
        } else if let Some(list) = find_bare_list(&body) {
            normalised.push(PlanNormalisation::BarePlanList);
            object = Some(serde_json::json!({ "executable_plan": list }));
        }
    }
    let Some(object) = object else { return Err(fail(PlanErrorKind::NoPlan)) };

    let text = |key: &str| object.get(key).and_then(Value::as_str).map(str::to_string);
    let mut plan = object.get("executable_plan").cloned().unwrap_or(Value::Null);
    if let (Value::String(s), true) = (&plan, lenient)
        && let Ok(list @ Value::Array(_)) = serde_json::from_str::<Value>(s)
    {
        normalised.push(PlanNormalisation::PlanAsString);
        plan = list;
    }
    let Value::Array(items) = plan else { return Err(fail(PlanErrorKind::NotAList)) };
    if items.len() > MAX_PLAN_STEPS {
        return Err(fail(PlanErrorKind::TooManySteps { count: items.len() }));
    }
    let mut steps = Vec::with_capacity(items.len());
    let mut name_mismatches = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let index = i + 1;
        let bad = |why: &str| fail(PlanErrorKind::BadStep { index, why: why.to_string() });
        let Value::Object(step) = item else { return Err(bad("the step is not an object")) };
        let id = match step.get("action_id") {
            Some(Value::Number(n)) => n.as_i64().ok_or_else(|| bad(&format!("{n} is not an integer")))?,
            Some(Value::String(s))
                if lenient && !s.trim().is_empty() && s.trim().bytes().all(|b| b.is_ascii_digit()) =>
            {
                if !normalised.contains(&PlanNormalisation::IdAsString) {
                    normalised.push(PlanNormalisation::IdAsString);
                }
                s.trim().parse::<i64>().map_err(|_| bad("the id is too large"))?
            }
            Some(other) => return Err(bad(&format!("{other} is not an integer"))),
            None => return Err(bad("it is missing")),
        };
        let last = skills.len().saturating_sub(1);
        let action_id = usize::try_from(id)
            .ok()
            .filter(|&k| k < skills.len())
            .ok_or_else(|| fail(PlanErrorKind::UnknownActionId { index, id, last }))?;
        let action_name = step.get("action_name").and_then(Value::as_str).map(str::to_string);
        if action_name.as_deref().is_some_and(|n| !same_skill(n, &skills[action_id])) {
            name_mismatches.push(i);
        }
        steps.push(PlanStep { action_id, action_name });
    }
    Ok(ParsedPlan {
        steps,
        visual_state: text("visual_state_description"),
        reflection: text("reasoning_and_reflection"),
        language_plan: text("language_plan"),
        thinking,
        name_mismatches,
        normalised,
    })
}

/// Names compared as a reader would: case, surrounding spaces and a final full stop aside.
fn same_skill(written: &str, skill: &str) -> bool {
    let clean = |s: &str| s.trim().trim_end_matches('.').trim().to_ascii_lowercase();
    clean(written) == clean(skill)
}

/// The first JSON object with an `executable_plan`, in a fence first, then anywhere in the text.
fn find_plan_object(body: &str) -> Option<Value> {
    fenced_blocks(body)
        .into_iter()
        .chain(std::iter::once(body))
        .find_map(|text| json_values(text, '{').find(|v| v.get("executable_plan").is_some()))
}

/// A list of step objects standing alone (every item an object with an `action_id`).
fn find_bare_list(body: &str) -> Option<Value> {
    fenced_blocks(body).into_iter().chain(std::iter::once(body)).find_map(|text| {
        json_values(text, '[').find(|v| {
            v.as_array().is_some_and(|items| !items.is_empty() && items.iter().all(|i| i.get("action_id").is_some()))
        })
    })
}

/// The JSON values starting at the first [`MAX_JSON_STARTS`] occurrences of `open` in `text` (bounded, so a reply
/// of a million brackets costs a bounded number of parses).
fn json_values(text: &str, open: char) -> impl Iterator<Item = Value> + '_ {
    text.char_indices().filter(move |(_, c)| *c == open).map(|(i, _)| i).take(MAX_JSON_STARTS).filter_map(
        move |start| {
            serde_json::Deserializer::from_str(&text[start..]).into_iter::<Value>().next().and_then(Result::ok)
        },
    )
}

//! From a raw call (name, keyed and positional arguments) to a validated [`Action`].

use praxis_envs::{Action, ActionError, ActionLimits, Direction, ReportStatus, Verb};
use serde_json::Value;

use super::{RawCall, ReplyErrorKind};

/// Function names (after lower-casing) accepted for each function of the action language.
pub const FUNCTION_NAMES: &[(&str, &str)] = &[
    ("navigate", "navigate"),
    ("move", "navigate"),
    ("interact_pixel", "interact_pixel"),
    ("interactpixel", "interact_pixel"),
    ("interact", "interact_pixel"),
    ("report", "report"),
];

/// The canonical function for a name, if it is one.
pub(crate) fn canonical_function(name: &str) -> Option<&'static str> {
    let word = name.trim().trim_matches(|c| c == '"' || c == '\'' || c == '`').to_ascii_lowercase();
    FUNCTION_NAMES.iter().find(|(from, _)| *from == word).map(|(_, to)| *to)
}

/// Keys accepted for navigate's direction and interact_pixel's verb (normalisation checks they are absent).
pub(crate) const DIRECTION_KEYS: &[&str] = &["direction", "dir", "move", "action"];
pub(crate) const VERB_KEYS: &[&str] = &["verb", "action", "interaction", "type"];

/// Argument slots per function: canonical name, then accepted keys.
const NAVIGATE: &[(&str, &[&str])] =
    &[("direction", DIRECTION_KEYS), ("steps", &["steps", "step", "n", "count", "magnitude", "amount"])];
const INTERACT: &[(&str, &[&str])] = &[("verb", VERB_KEYS), ("x", &["x"]), ("y", &["y"])];
const REPORT: &[(&str, &[&str])] =
    &[("status", &["status", "result", "outcome"]), ("answer", &["answer", "response", "text"])];
/// Keys whose value is a whole `[x, y]` point.
const POINT_KEYS: &[&str] = &["point", "pixel", "coords", "coordinates", "coordinate", "position", "xy"];

fn from_action_error(e: ActionError) -> ReplyErrorKind {
    let message = e.to_string();
    match e {
        ActionError::StepsOutOfRange { .. } => ReplyErrorKind::StepsOutOfRange { message },
        ActionError::CoordinateOutOfRange { .. } => ReplyErrorKind::CoordinateOutOfRange { message },
        ActionError::Unknown { what, .. } => ReplyErrorKind::UnknownValue { what: what.to_string(), message },
    }
}

/// Fills slots from keyed arguments first, then positional ones in order. A positional `[x, y]` (or a point key)
/// fills both coordinates.
fn fill_slots(function: &str, slots: &[(&str, &[&str])], args: &[(Option<String>, Value)]) -> Vec<Option<Value>> {
    let mut filled: Vec<Option<Value>> = vec![None; slots.len()];
    let mut positional = Vec::new();
    for (key, value) in args {
        match key {
            Some(k) => {
                let k = k.trim().to_ascii_lowercase();
                if function == "interact_pixel" && POINT_KEYS.contains(&k.as_str()) {
                    if let Some((x, y)) = as_point(value) {
                        filled[1].get_or_insert(x);
                        filled[2].get_or_insert(y);
                    }
                } else if let Some(i) = slots.iter().position(|(_, keys)| keys.contains(&k.as_str()))
                    && filled[i].is_none()
                {
                    filled[i] = Some(value.clone());
                }
            }
            None => positional.push(value.clone()),
        }
    }
    let mut positional = positional.into_iter();
    let mut i = 0;
    while i < slots.len() {
        if filled[i].is_some() {
            i += 1;
            continue;
        }
        let Some(value) = positional.next() else { break };
        if function == "interact_pixel"
            && i == 1
            && let Some((x, y)) = as_point(&value)
        {
            filled[1] = Some(x);
            filled[2].get_or_insert(y);
            i += 1;
            continue;
        }
        filled[i] = Some(value);
        i += 1;
    }
    filled
}

fn as_point(value: &Value) -> Option<(Value, Value)> {
    match value {
        Value::Array(items) if items.len() == 2 => Some((items[0].clone(), items[1].clone())),
        Value::Object(map) => Some((map.get("x")?.clone(), map.get("y")?.clone())),
        Value::String(s) => {
            let inner = s.trim().trim_start_matches(['(', '[']).trim_end_matches([')', ']']);
            let mut parts = inner.split(',');
            let x = parts.next()?.trim();
            let y = parts.next()?.trim();
            if parts.next().is_some() || x.is_empty() || y.is_empty() {
                return None;
            }
            Some((Value::String(x.to_string()), Value::String(y.to_string())))
        }
        _ => None,
    }
}

fn text_of(value: &Value) -> String {
    match value {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn number_of(function: &str, argument: &str, value: &Value) -> Result<f64, ReplyErrorKind> {
    let n = match value {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => s.trim().trim_matches(|c| c == '"' || c == '\'').trim().parse::<f64>().ok(),
        _ => None,
    };
    n.ok_or_else(|| ReplyErrorKind::BadArgument {
        function: function.to_string(),
        argument: argument.to_string(),
        why: format!("{} is not a number", text_of(value)),
    })
}

fn require(function: &str, argument: &str, value: Option<Value>) -> Result<Value, ReplyErrorKind> {
    value.ok_or_else(|| ReplyErrorKind::MissingArgument {
        function: function.to_string(),
        argument: argument.to_string(),
    })
}

pub(crate) fn build(call: &RawCall, limits: &ActionLimits) -> Result<Action, ReplyErrorKind> {
    let function =
        canonical_function(&call.name).ok_or_else(|| ReplyErrorKind::UnknownFunction { name: call.name.clone() })?;
    let action = match function {
        "navigate" => {
            let mut slots = fill_slots(function, NAVIGATE, &call.args).into_iter();
            let direction = require(function, "direction", slots.next().flatten())?;
            let direction = Direction::parse(&text_of(&direction)).map_err(from_action_error)?;
            // `navigate(forward)` plainly means one step; the tool schema still marks steps as required.
            let steps = match slots.next().flatten() {
                None => 1.0,
                Some(v) => number_of(function, "steps", &v)?,
            };
            if steps.fract() != 0.0 || !steps.is_finite() || steps < 0.0 || steps > f64::from(u32::MAX) {
                return Err(ReplyErrorKind::StepsOutOfRange {
                    message: format!(
                        "steps {steps} is out of range: use an integer from 1 to {}",
                        limits.max_navigate_steps
                    ),
                });
            }
            Action::Navigate { direction, steps: steps as u32 }
        }
        "interact_pixel" => {
            let mut slots = fill_slots(function, INTERACT, &call.args).into_iter();
            let verb = require(function, "verb", slots.next().flatten())?;
            let verb = Verb::parse(&text_of(&verb)).map_err(from_action_error)?;
            let x = number_of(function, "x", &require(function, "x", slots.next().flatten())?)?;
            let y = number_of(function, "y", &require(function, "y", slots.next().flatten())?)?;
            Action::InteractPixel { verb, x, y }
        }
        _ => {
            let mut slots = fill_slots(function, REPORT, &call.args).into_iter();
            let status = require(function, "status", slots.next().flatten())?;
            let status = match &status {
                Value::Bool(true) => ReportStatus::Success,
                Value::Bool(false) => ReportStatus::Failure,
                other => ReportStatus::parse(&text_of(other)).map_err(from_action_error)?,
            };
            let answer = slots
                .next()
                .flatten()
                .filter(|v| !v.is_null())
                .map(|v| canonical_answer(&text_of(&v)))
                .filter(|a| !a.is_empty());
            Action::Report { status, answer }
        }
    };
    action.validate(limits).map_err(from_action_error)?;
    Ok(action)
}

/// Trims quotes, spaces and end punctuation from an answer; case is kept (the scorer normalises).
fn canonical_answer(raw: &str) -> String {
    raw.trim().trim_matches(|c: char| c == '"' || c == '\'' || c == '`' || c == '.' || c.is_whitespace()).to_string()
}

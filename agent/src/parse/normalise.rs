//! Normalisations: unambiguous variants real models write that the strict forms refuse, each applied only when the
//! reply holds no strictly valid call and only when the result is certain, and each recorded in the step's trace.
//! `--strict-replies` turns them all off (for comparisons with harnesses that do not accept them).
//!
//! | normalisation | the model wrote | read as |
//! |---|---|---|
//! | `call_text_as_name` | `{"name": "interact_pixel(pick, 974, 953)", "arguments": {"verb": "pick", "x": 974, "y": 953}}` | `interact_pixel(pick, 974, 953)` (the arguments, if any, must agree) |
//! | `verb_as_name` | `{"name": "pick", "arguments": {"x": 500, "y": 440}}` | `interact_pixel(pick, 500, 440)` |
//! | `direction_as_name` | `{"name": "turn_left", "arguments": {"steps": 2}}` | `navigate(turn_left, 2)` |
//! | `closed_brackets` | `{"name": "navigate", "arguments": {"direction": "forward", "steps": 2}` | the same with its final `}` |

use praxis_envs::{Action, ActionLimits, Direction, Verb};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::{RawCall, build, call_text};

/// One normalisation, as the trace names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Normalisation {
    /// The call text written as the function name (with arguments that agree, or none).
    CallTextAsName,
    /// A verb written as the function name: an `interact_pixel` call.
    VerbAsName,
    /// A direction written as the function name: a `navigate` call.
    DirectionAsName,
    /// A JSON call cut off only by its final brackets, closed.
    ClosedBrackets,
}

impl Normalisation {
    /// The name the trace records.
    pub fn as_str(self) -> &'static str {
        match self {
            Normalisation::CallTextAsName => "call_text_as_name",
            Normalisation::VerbAsName => "verb_as_name",
            Normalisation::DirectionAsName => "direction_as_name",
            Normalisation::ClosedBrackets => "closed_brackets",
        }
    }
}

/// A call whose function name is not one: the action it certainly means, if it certainly means one.
pub(crate) fn rename(call: &RawCall, limits: &ActionLimits) -> Option<(Action, Normalisation)> {
    let name = call.name.trim();
    // The call text as the name: it must hold exactly one call, and any arguments must say the same.
    if name.contains('(')
        && let Some(inner) = call_text::find_calls(name)
        && let [inner] = inner.as_slice()
        && let Ok(from_name) = build::build(inner, limits)
    {
        if call.args.is_empty() {
            return Some((from_name, Normalisation::CallTextAsName));
        }
        let with_args = RawCall { name: inner.name.clone(), args: call.args.clone() };
        return match build::build(&with_args, limits) {
            Ok(from_args) if from_args == from_name => Some((from_name, Normalisation::CallTextAsName)),
            _ => None,
        };
    }
    // A verb or a direction as the name: the call it is an argument of, unless the arguments name another.
    let as_argument = |function: &str, slot: &str, keys: &[&str], n: Normalisation| {
        if call.args.iter().any(|(k, _)| k.as_deref().is_some_and(|k| keys.contains(&k))) {
            return None;
        }
        let mut args = vec![(Some(slot.to_string()), Value::String(name.to_string()))];
        args.extend(call.args.iter().cloned());
        build::build(&RawCall { name: function.into(), args }, limits).ok().map(|a| (a, n))
    };
    if Verb::parse(name).is_ok() {
        return as_argument("interact_pixel", "verb", build::VERB_KEYS, Normalisation::VerbAsName);
    }
    if Direction::parse(name).is_ok() {
        return as_argument("navigate", "direction", build::DIRECTION_KEYS, Normalisation::DirectionAsName);
    }
    None
}

/// `text` with the brackets a JSON value cut off at its end still needs, when that is all it lacks: the value
/// must start in `text` and run to its end, outside any string. `None` when nothing needs closing.
pub(crate) fn close_brackets(text: &str) -> Option<String> {
    let trimmed = text.trim_end();
    let starts = trimmed.char_indices().filter(|(_, c)| *c == '{' || *c == '[').map(|(i, _)| i).take(64);
    for start in starts {
        let mut stream = serde_json::Deserializer::from_str(&trimmed[start..]).into_iter::<Value>();
        let cut_off = matches!(stream.next(), Some(Err(e)) if e.is_eof());
        if !cut_off {
            continue;
        }
        let (mut open, mut in_string, mut escaped) = (Vec::new(), false, false);
        for c in trimmed[start..].chars() {
            match (in_string, escaped, c) {
                (true, true, _) => escaped = false,
                (true, false, '\\') => escaped = true,
                (true, false, '"') => in_string = false,
                (true, false, _) => {}
                (false, _, '"') => in_string = true,
                (false, _, '{') => open.push('}'),
                (false, _, '[') => open.push(']'),
                (false, _, '}' | ']') => {
                    open.pop();
                }
                _ => {}
            }
        }
        if in_string || open.is_empty() || open.len() > 8 {
            return None;
        }
        let mut closed = trimmed.to_string();
        closed.extend(open.iter().rev());
        return Some(closed);
    }
    None
}

/// A tool call's arguments with their final brackets closed, when they are a JSON string cut off there.
pub(crate) fn close_arguments(arguments: &Value) -> Option<Value> {
    let Value::String(s) = arguments else { return None };
    if serde_json::from_str::<Value>(s).is_ok() {
        return None;
    }
    close_brackets(s).map(Value::String)
}

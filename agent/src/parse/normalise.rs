//! Normalisations: unambiguous variants real models write that the strict forms refuse, each applied only when the
//! reply holds no strictly valid call and only when the result is certain, and each recorded in the step's trace.
//! `--strict-replies` turns them all off (for comparisons with harnesses that do not accept them).
//!
//! | normalisation | the model wrote | read as |
//! |---|---|---|
//! | `call_text_as_name` | `{"name": "interact_pixel(pick, 974, 953)", "arguments": {"verb": "pick", "x": 974, "y": 953}}` | `interact_pixel(pick, 974, 953)` (the arguments, if any, must agree) |
//! | `verb_as_name` | `{"name": "pick", "arguments": {"x": 500, "y": 440}}` | `interact_pixel(pick, 500, 440)` (an argument naming the verb must name the same one) |
//! | `direction_as_name` | `{"name": "turn_left", "arguments": {"steps": 2}}` | `navigate(turn_left, 2)` (likewise for the direction) |
//! | `closed_brackets` | `{"name": "navigate", "arguments": {"direction": "forward", "steps": 2}` | the same with its final `}` |

use praxis_envs::{Action, ActionLimits, Direction, Verb};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::{RawCall, ReplyErrorKind, build, call_text};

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
        praxis_envs::variant_name::variant_name(&self)
    }
}

/// The actions of `calls`, and the normalisations that made any of them (only with `lenient`: a call whose
/// function name is none, read as the call it certainly means, see [`rename`]).
pub(crate) fn build_all(
    calls: &[RawCall],
    limits: &ActionLimits,
    lenient: bool,
) -> Result<(Vec<Action>, Vec<Normalisation>), ReplyErrorKind> {
    if calls.is_empty() {
        return Err(ReplyErrorKind::NoCall);
    }
    let (mut actions, mut applied) = (Vec::with_capacity(calls.len()), Vec::new());
    for call in calls {
        match build::build(call, limits) {
            Ok(a) => actions.push(a),
            Err(e @ ReplyErrorKind::UnknownFunction { .. }) if lenient => {
                let (a, n) = rename(call, limits).ok_or(e)?;
                actions.push(a);
                applied.push(n);
            }
            Err(e) => return Err(e),
        }
    }
    Ok((actions, applied))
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
    // A verb or a direction as the name: the call it is an argument of, unless the arguments name another (an
    // argument repeating the same one says nothing new, and is read once).
    let as_argument = |function: &str, slot: &str, keys: &[&str], same: &dyn Fn(&str) -> bool, n: Normalisation| {
        let mut args = vec![(Some(slot.to_string()), Value::String(name.to_string()))];
        for (key, value) in &call.args {
            if key.as_deref().is_some_and(|k| keys.contains(&k)) {
                if !value.as_str().is_some_and(same) {
                    return None;
                }
                continue;
            }
            args.push((key.clone(), value.clone()));
        }
        build::build(&RawCall { name: function.into(), args }, limits).ok().map(|a| (a, n))
    };
    if let Ok(verb) = Verb::parse(name) {
        let same = |v: &str| Verb::parse(v).is_ok_and(|v| v == verb);
        return as_argument("interact_pixel", "verb", build::VERB_KEYS, &same, Normalisation::VerbAsName);
    }
    if let Ok(direction) = Direction::parse(name) {
        let same = |d: &str| Direction::parse(d).is_ok_and(|d| d == direction);
        return as_argument("navigate", "direction", build::DIRECTION_KEYS, &same, Normalisation::DirectionAsName);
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

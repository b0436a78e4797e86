//! Calls written as JSON: native tool-call arguments, bare or fenced objects and lists, EmbodiedBench plans.

use serde_json::Value;

use super::build::canonical_function;
use super::{RawCall, ReplyErrorKind, call_text};

/// How many `{` / `[` starts are tried before giving up: bounds the work on long garbage replies.
pub(crate) const MAX_JSON_STARTS: usize = 64;

/// A call from a function name and its arguments (a JSON string, an object, or null).
pub(crate) fn call_from_name_and_arguments(name: &str, arguments: &Value) -> Result<RawCall, ReplyErrorKind> {
    let bad =
        |why: String| ReplyErrorKind::BadArgument { function: name.to_string(), argument: "arguments".into(), why };
    let mut args = arguments.clone();
    // Arguments arrive as a JSON string, sometimes encoded twice.
    for _ in 0..2 {
        if let Value::String(s) = &args {
            let s = s.trim();
            args = if s.is_empty() {
                Value::Object(Default::default())
            } else {
                serde_json::from_str(s).map_err(|e| bad(format!("not valid JSON ({e}): {s}")))?
            };
        }
    }
    let args = match args {
        Value::Null => Vec::new(),
        Value::Object(map) => map.into_iter().map(|(k, v)| (Some(k), v)).collect(),
        Value::Array(items) => items.into_iter().map(|v| (None, v)).collect(),
        other => vec![(None, other)],
    };
    Ok(RawCall { name: name.to_string(), args })
}

/// Finds the first JSON value in `body` (fenced blocks first) that holds calls.
pub(crate) fn find_json_calls(body: &str) -> Result<Option<Vec<RawCall>>, ReplyErrorKind> {
    for block in fenced_blocks(body) {
        if let Some(calls) = first_value_with_calls(block)? {
            return Ok(Some(calls));
        }
    }
    first_value_with_calls(body)
}

/// Contents of ``` fences (the language tag, if any, dropped).
pub(crate) fn fenced_blocks(body: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = body;
    while let Some(open) = rest.find("```") {
        let after = &rest[open + 3..];
        let content_start = after.find('\n').map_or(after.len(), |n| n + 1);
        let content = &after[content_start..];
        match content.find("```") {
            Some(close) => {
                out.push(&content[..close]);
                rest = &content[close + 3..];
            }
            None => {
                out.push(content);
                break;
            }
        }
    }
    out
}

fn first_value_with_calls(text: &str) -> Result<Option<Vec<RawCall>>, ReplyErrorKind> {
    let starts = text.char_indices().filter(|(_, c)| *c == '{' || *c == '[').map(|(i, _)| i).take(MAX_JSON_STARTS);
    for start in starts {
        let mut stream = serde_json::Deserializer::from_str(&text[start..]).into_iter::<Value>();
        if let Some(Ok(value)) = stream.next()
            && let Some(calls) = calls_in_value(&value)?
        {
            return Ok(Some(calls));
        }
    }
    Ok(None)
}

/// The calls a JSON value holds, or `None` when it does not look like calls at all.
pub(crate) fn calls_in_value(value: &Value) -> Result<Option<Vec<RawCall>>, ReplyErrorKind> {
    match value {
        Value::Array(items) => {
            let mut calls = Vec::new();
            for item in items {
                if let Some(mut c) = calls_in_value(item)? {
                    calls.append(&mut c);
                }
            }
            Ok(if calls.is_empty() { None } else { Some(calls) })
        }
        Value::String(s) => Ok(call_text::find_calls(s)),
        Value::Object(map) => {
            for key in ["tool_calls", "executable_plan", "actions", "plan"] {
                if let Some(inner) = map.get(key)
                    && let Some(calls) = calls_in_value(inner)?
                {
                    return Ok(Some(calls));
                }
            }
            if let Some(Value::Object(function)) = map.get("function")
                && let Some(Value::String(name)) = function.get("name")
            {
                let args = function.get("arguments").or_else(|| function.get("parameters")).unwrap_or(&Value::Null);
                return call_from_name_and_arguments(name, args).map(|c| Some(vec![c]));
            }
            if let Some(Value::String(name)) = map.get("name")
                && let Some(args) = map.get("arguments").or_else(|| map.get("parameters")).or_else(|| map.get("args"))
            {
                return call_from_name_and_arguments(name, args).map(|c| Some(vec![c]));
            }
            // Flat forms: {"name": "navigate", "direction": ...} or {"action": "navigate", ...}.
            for key in ["name", "function", "action", "tool"] {
                if let Some(Value::String(name)) = map.get(key)
                    && canonical_function(name).is_some()
                {
                    let args = map.iter().filter(|(k, _)| k.as_str() != key).map(|(k, v)| (Some(k.clone()), v.clone()));
                    return Ok(Some(vec![RawCall { name: name.clone(), args: args.collect() }]));
                }
            }
            // EmbodiedBench-style {"action_name": "navigate(forward, 2)"} or {"action": "report(success)"}.
            for key in ["action_name", "action", "call"] {
                if let Some(Value::String(text)) = map.get(key)
                    && let Some(calls) = call_text::find_calls(text)
                {
                    return Ok(Some(calls));
                }
            }
            Ok(None)
        }
        _ => Ok(None),
    }
}

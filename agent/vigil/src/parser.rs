//! VIGIL's reading of a model's reply text, as `vigil/agent/parser.py` does it (`parse_agent_response` over a
//! string): think blocks stripped (an unfinished one leaves nothing), fenced blocks tried, then the whole text, each
//! with VIGIL's repairs (smart quotes, trailing commas), then the last `{...}` holding a `skill_name`; a nested
//! payload promoted (`output`, `result`, `tool_call`, `choices`, ...); the primitive aliases (`move_forward`,
//! `turn_left`, `look_up`, ...) turned into their skills. What it returns still has to pass
//! [`crate::actions::validate`].
//!
//! Where Python's `json` and serde_json differ: Python reads `NaN` and `Infinity` as numbers, serde_json refuses
//! them, so a reply that writes one is unreadable here and readable in VIGIL.

use serde_json::{Map, Value, json};

use crate::python;

/// What a reply asked for, before validation.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedReply {
    /// The skill's name (an alias turned into its skill).
    pub skill_name: String,
    /// Its arguments (an alias's defaults under the ones given).
    pub arguments: Map<String, Value>,
    /// The alias the reply used, if it used one.
    pub coerced_from: Option<String>,
    /// The reply's `thought`, if it gave one.
    pub thought: Option<String>,
}

/// Why a reply gives no action (each is one protocol failure).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParseError {
    /// No JSON object could be read from it (an unfinished think block leaves nothing to read).
    #[error("the reply holds no valid JSON object")]
    NoObject,
    /// The JSON it holds is not an object.
    #[error("the reply's JSON is not one object")]
    NotAnObject,
    /// The object names no skill.
    #[error("the reply's object has no skill_name")]
    NoSkillName,
    /// `arguments` is absent or not an object.
    #[error("the reply's arguments are not an object")]
    ArgumentsNotObject,
    /// A `skill_surface` other than action, strategy or construct.
    #[error("unsupported skill_surface {surface:?}")]
    Surface {
        /// What was given.
        surface: String,
    },
}

/// Where a nested payload may be (`_NESTED_PAYLOAD_KEYS`), in VIGIL's order.
const NESTED: [&str; 10] = [
    "output",
    "result",
    "data",
    "decision",
    "response",
    "message",
    "assistant_response",
    "tool_call",
    "tool_calls",
    "choices",
];

/// `_PRIMITIVE_ACTION_ALIASES`: a name and the arguments it stands for.
fn alias(name: &str) -> Option<(&'static str, Value)> {
    Some(match name {
        "move_forward" => ("navigate", json!({"mode": "forward", "magnitude": 1})),
        "move_backward" => ("navigate", json!({"mode": "backward", "magnitude": 1})),
        "turn_left" => ("navigate", json!({"mode": "turn_left", "magnitude": 90})),
        "turn_right" => ("navigate", json!({"mode": "turn_right", "magnitude": 90})),
        "look_up" => ("look", json!({"direction": "up", "magnitude": 30})),
        "look_down" => ("look", json!({"direction": "down", "magnitude": 30})),
        _ => return None,
    })
}

/// `extract_agent_payload` of a reply's text: its one JSON object, a nested payload promoted; an error where VIGIL's
/// raises `ValueError` (what its correction retries ask again on).
pub fn extract_payload(text: &str) -> Result<Map<String, Value>, ParseError> {
    match extract_json_block(text)? {
        Value::Object(map) => Ok(promote_nested(map)),
        _ => Err(ParseError::NotAnObject),
    }
}

/// `looks_like_observation_echo`: a payload with no skill that repeats the frame's metadata or an env's feedback.
pub fn looks_like_observation_echo(payload: &Map<String, Value>) -> bool {
    if !skill_name_of(payload).is_empty() {
        return false;
    }
    let has = |keys: &[&str]| keys.iter().all(|k| payload.contains_key(*k));
    has(&["observation_id", "image_size"]) || has(&["frame_id", "image_size"]) || has(&["error_message", "is_holding"])
}

/// `_canonical_payload_text`: the payload's protocol keys only (`skill_name`, `arguments`, `skill_surface`,
/// `thought`, `cognitive_state`, in that order), compact.
pub fn canonical_payload_text(payload: &Map<String, Value>) -> String {
    let fields: Vec<String> = ["skill_name", "arguments", "skill_surface", "thought", "cognitive_state"]
        .iter()
        .filter_map(|k| payload.get(*k).map(|v| format!("{}:{v}", Value::String((*k).to_string()))))
        .collect();
    format!("{{{}}}", fields.join(","))
}

/// `parse_agent_response` of a reply's text.
pub fn parse_reply(text: &str) -> Result<ParsedReply, ParseError> {
    let data = extract_payload(text)?;
    let skill_name = skill_name_of(&data);
    if skill_name.is_empty() {
        return Err(ParseError::NoSkillName);
    }
    let Some(Value::Object(given)) = data.get("arguments") else { return Err(ParseError::ArgumentsNotObject) };
    let (skill_name, arguments, coerced_from) = match alias(&skill_name) {
        Some((canonical, Value::Object(mut defaults))) => {
            defaults.extend(given.clone());
            (canonical.to_string(), defaults, Some(skill_name))
        }
        _ => (skill_name, given.clone(), None),
    };
    let raw_surface = data.get("skill_surface").filter(|v| python::truthy(v)).map(python::to_str);
    let surface = raw_surface.map_or_else(|| "action".to_string(), |s| s.trim().to_lowercase());
    let surface = if surface.is_empty() || surface == "primitive" { "action".to_string() } else { surface };
    if !matches!(surface.as_str(), "action" | "strategy" | "construct") {
        return Err(ParseError::Surface { surface });
    }
    let thought = data.get("thought").filter(|v| !v.is_null()).map(|v| python::to_str(v).trim().to_string());
    Ok(ParsedReply { skill_name, arguments, coerced_from, thought: thought.filter(|t| !t.is_empty()) })
}

/// `str(payload.get("skill_name") or "").strip()`.
fn skill_name_of(map: &Map<String, Value>) -> String {
    map.get("skill_name").filter(|v| python::truthy(v)).map(python::to_str).unwrap_or_default().trim().to_string()
}

/// `extract_json_block(text, allow_repair=True)`.
fn extract_json_block(text: &str) -> Result<Value, ParseError> {
    let text = strip_thinking(text.trim());
    if text.contains("```") {
        for block in text.split("```") {
            let mut block = block.trim();
            if block.is_empty() {
                continue;
            }
            if block.get(..4).is_some_and(|head| head.eq_ignore_ascii_case("json")) {
                block = block[4..].trim();
            }
            if let Ok(v) = serde_json::from_str::<Value>(block) {
                return Ok(v);
            }
            if let Some(repaired) = repair(block) {
                return Ok(repaired);
            }
        }
    }
    if let Ok(v) = serde_json::from_str::<Value>(&text) {
        return Ok(v);
    }
    if let Some(repaired) = repair(&text) {
        return Ok(repaired);
    }
    let found = objects_in(&text);
    let with_skill = found.iter().rev().find(|m| !skill_name_of(m).is_empty());
    with_skill.or(found.last()).map(|m| Value::Object(m.clone())).ok_or(ParseError::NoObject)
}

/// `repair_json_like_text`: smart quotes made plain, commas before a closing bracket dropped; an object or nothing.
fn repair(text: &str) -> Option<Value> {
    let candidate = text.trim();
    if candidate.is_empty() {
        return None;
    }
    let quoted = candidate.replace(['\u{201c}', '\u{201d}'], "\"").replace(['\u{2018}', '\u{2019}'], "'");
    let mut out = String::with_capacity(quoted.len());
    let chars: Vec<char> = quoted.chars().collect();
    for (i, c) in chars.iter().enumerate() {
        if *c == ',' {
            let next = chars[i + 1..].iter().find(|c| !c.is_whitespace());
            if matches!(next, Some('}' | ']')) {
                continue;
            }
        }
        out.push(*c);
    }
    serde_json::from_str::<Value>(&out).ok().filter(Value::is_object)
}

/// The JSON value that starts at `at` in `text` and where it ends (`json.JSONDecoder.raw_decode`).
fn value_at(text: &str, at: usize) -> Option<(Value, usize)> {
    let mut stream = serde_json::Deserializer::from_str(&text[at..]).into_iter::<Value>();
    match stream.next() {
        Some(Ok(v)) => Some((v, at + stream.byte_offset())),
        _ => None,
    }
}

/// `_extract_json_dicts_via_raw_decode`: every object that parses where a `{` stands, scanning past each one read.
fn objects_in(text: &str) -> Vec<Map<String, Value>> {
    let mut found = Vec::new();
    let mut at = 0;
    while let Some(offset) = text[at..].find('{') {
        let start = at + offset;
        match value_at(text, start) {
            Some((Value::Object(map), end)) => {
                found.push(map);
                at = end;
            }
            Some((_, end)) => at = end,
            None => at = start + 1,
        }
    }
    found
}

/// `strip_thinking_tags`: the text outside `<think>` / `<thinking>` blocks (any case), complete JSON values left
/// as they are so a tag inside a string stays; a closing tag with nothing open drops what came before it (the
/// opening tag may have been in the template); an unfinished or mismatched block leaves nothing.
pub fn strip_thinking(text: &str) -> String {
    if !has_tag(text) {
        return text.trim().to_string();
    }
    let mut visible = String::new();
    let mut opened: Vec<bool> = Vec::new(); // true: "thinking", false: "think"
    let mut at = 0;
    while at < text.len() {
        let rest = &text[at..];
        if rest.starts_with(['{', '['])
            && let Some((_, end)) = value_at(text, at)
        {
            if opened.is_empty() {
                visible.push_str(&text[at..end]);
            }
            at = end;
            continue;
        }
        if let Some((closing, thinking, len)) = tag_at(rest) {
            if closing {
                match opened.pop() {
                    Some(open) if open != thinking => return String::new(),
                    Some(_) => {}
                    None => visible.clear(),
                }
            } else {
                opened.push(thinking);
            }
            at += len;
            continue;
        }
        let c = rest.chars().next().unwrap_or(' ');
        if opened.is_empty() {
            visible.push(c);
        }
        at += c.len_utf8();
    }
    if opened.is_empty() { visible.trim().to_string() } else { String::new() }
}

fn has_tag(text: &str) -> bool {
    text.match_indices('<').any(|(i, _)| tag_at(&text[i..]).is_some())
}

/// A `</?(think|thinking)\s*>` tag at the start of `s`: whether it closes, whether it is "thinking", its length.
fn tag_at(s: &str) -> Option<(bool, bool, usize)> {
    let rest = s.strip_prefix('<')?;
    let (closing, rest) = match rest.strip_prefix('/') {
        Some(r) => (true, r),
        None => (false, rest),
    };
    let starts =
        |word: &str| rest.as_bytes().get(..word.len()).is_some_and(|b| b.eq_ignore_ascii_case(word.as_bytes()));
    let (thinking, name_len) = if starts("thinking") {
        (true, 8)
    } else if starts("think") {
        (false, 5)
    } else {
        return None;
    };
    let after = rest.get(name_len..)?;
    let spaces = after.len() - after.trim_start().len();
    after[spaces..].starts_with('>').then_some((closing, thinking, s.len() - after.len() + spaces + 1))
}

/// `promote_nested_agent_payload`: an object without a skill name takes the first nested one that has one
/// (VIGIL's keys first, then any other object), keeping the outer `thought`, `cognitive_state` and `diagnostics`.
fn promote_nested(payload: Map<String, Value>) -> Map<String, Value> {
    if !skill_name_of(&payload).is_empty() {
        return payload;
    }
    let mut candidates: Vec<Map<String, Value>> = Vec::new();
    for key in NESTED {
        match payload.get(key) {
            Some(Value::Object(inner)) => candidates.push(inner.clone()),
            Some(Value::Array(items)) if key == "choices" => {
                let content = items.first().and_then(|c| c.get("message")).and_then(|m| m.get("content"));
                match content {
                    Some(Value::Object(inner)) => candidates.push(inner.clone()),
                    Some(Value::String(s)) if !s.trim().is_empty() => {
                        if let Ok(Value::Object(inner)) = extract_json_block(s) {
                            candidates.push(inner);
                        }
                    }
                    _ => {}
                }
            }
            _ => {}
        }
    }
    for (key, value) in &payload {
        if let Value::Object(inner) = value
            && !NESTED.contains(&key.as_str())
        {
            candidates.push(inner.clone());
        }
    }
    for inner in candidates {
        if skill_name_of(&inner).is_empty() {
            continue;
        }
        let mut merged = inner;
        for key in ["thought", "cognitive_state", "diagnostics"] {
            if let Some(v) = payload.get(key)
                && !merged.contains_key(key)
            {
                merged.insert(key.into(), v.clone());
            }
        }
        return merged;
    }
    payload
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(text: &str) -> (String, Value) {
        let p = parse_reply(text).unwrap_or_else(|e| panic!("{text:?}: {e}"));
        (p.skill_name, Value::Object(p.arguments))
    }

    /// vigil/agent/parser.py: think blocks, fences, repairs, the last object with a skill name, nesting, aliases.
    #[test]
    fn replies_read_as_vigils_parser_reads_them() {
        let call = r#"{"skill_name": "navigate", "arguments": {"mode": "forward", "magnitude": 2}}"#;
        let want = ("navigate".to_string(), json!({"mode": "forward", "magnitude": 2}));
        assert_eq!(parsed(call), want);
        assert_eq!(parsed(&format!("<think>I should {{go}} on</think>\n{call}")), want, "a think block");
        assert_eq!(parsed(&format!("planning...</think>{call}")), want, "a think block opened by the template");
        assert_eq!(parsed(&format!("Here it is:\n```json\n{call}\n```\nDone.")), want, "a fence");
        let smart = "{\u{201c}skill_name\u{201d}: \u{201c}navigate\u{201d}, \u{201c}arguments\u{201d}: {\u{201c}mode\u{201d}: \u{201c}forward\u{201d}, \u{201c}magnitude\u{201d}: 2,},}";
        assert_eq!(parsed(smart), want, "smart quotes and trailing commas");
        let two =
            format!(r#"I considered {{"skill_name": "look", "arguments": {{}}}} then chose {call} and {{"note": 1}}"#);
        assert_eq!(parsed(&two), want, "the last object with a skill name");
        let nested = format!(r#"{{"thought": "near", "tool_call": {call}}}"#);
        let p = parse_reply(&nested).unwrap();
        assert_eq!((p.skill_name.as_str(), p.thought.as_deref()), ("navigate", Some("near")), "a nested payload");
        let choices =
            format!(r#"{{"choices": [{{"message": {{"content": {}}}}}]}}"#, serde_json::to_string(call).unwrap());
        assert_eq!(parsed(&choices), want, "a chat completion's content");
        let p = parse_reply(r#"{"skill_name": "move_forward", "arguments": {}}"#).unwrap();
        assert_eq!((p.skill_name.as_str(), p.coerced_from.as_deref()), ("navigate", Some("move_forward")));
        assert_eq!(Value::Object(p.arguments), json!({"mode": "forward", "magnitude": 1}));
        let p = parse_reply(r#"{"skill_name": "look_up", "arguments": {"magnitude": 10}}"#).unwrap();
        assert_eq!(Value::Object(p.arguments), json!({"direction": "up", "magnitude": 10}), "given over the alias's");
        let p = parse_reply(r#"{"skill_name": "report", "arguments": {"text": "</think> is a tag"}}"#).unwrap();
        assert_eq!(p.arguments["text"], "</think> is a tag", "a tag inside a JSON string is text");
    }

    #[test]
    fn replies_without_an_action_fail_as_vigils_do() {
        assert_eq!(
            parse_reply("<think>still thinking {\"skill_name\": \"look\", \"arguments\": {}}"),
            Err(ParseError::NoObject)
        );
        assert_eq!(parse_reply("<think>a</thinking>{}"), Err(ParseError::NoObject), "mismatched tags");
        assert_eq!(parse_reply("I will walk forward."), Err(ParseError::NoObject));
        assert_eq!(parse_reply("[1, 2]"), Err(ParseError::NotAnObject));
        assert_eq!(parse_reply(r#"{"arguments": {}}"#), Err(ParseError::NoSkillName));
        assert_eq!(parse_reply(r#"{"skill_name": "look", "arguments": [1]}"#), Err(ParseError::ArgumentsNotObject));
        assert_eq!(parse_reply(r#"{"skill_name": "look"}"#), Err(ParseError::ArgumentsNotObject));
        assert!(matches!(
            parse_reply(r#"{"skill_name": "look", "arguments": {}, "skill_surface": "plan"}"#),
            Err(ParseError::Surface { .. })
        ));
        let p = parse_reply(r#"{"skill_name": "look", "arguments": {}, "skill_surface": "Primitive"}"#);
        assert!(p.is_ok(), "primitive is read as action");
    }

    /// `vigil/agent/parser.py` (`extract_agent_payload`, `looks_like_observation_echo`) and
    /// `vigil/agent/model.py` (`_canonical_payload_text`): what VIGIL's correction retries test and resend.
    #[test]
    fn payloads_echoes_and_their_canonical_text_are_vigils() {
        assert_eq!(extract_payload("no json here"), Err(ParseError::NoObject));
        assert_eq!(extract_payload("[1]"), Err(ParseError::NotAnObject));
        let echo = extract_payload(r#"{"frame_id":"step_0","image_size":{"width":640,"height":480}}"#).unwrap();
        assert!(looks_like_observation_echo(&echo));
        assert_eq!(canonical_payload_text(&echo), "{}");
        let feedback = extract_payload(r#"{"error_message": "", "is_holding": false}"#).unwrap();
        assert!(looks_like_observation_echo(&feedback));
        let action = extract_payload(
            r#"{"output": {"skill_name": "look", "arguments": {"direction": "up", "magnitude": 30}}, "thought": "t"}"#,
        )
        .unwrap();
        assert!(!looks_like_observation_echo(&action));
        assert_eq!(
            canonical_payload_text(&action),
            r#"{"skill_name":"look","arguments":{"direction":"up","magnitude":30},"thought":"t"}"#
        );
        let skill_and_size = extract_payload(r#"{"skill_name": "look", "frame_id": "x", "image_size": 1}"#).unwrap();
        assert!(!looks_like_observation_echo(&skill_and_size), "a payload naming a skill is no echo");
    }
}

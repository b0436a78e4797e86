//! `<tool_call>` text blocks: Hermes JSON inside, or the Qwen3.5 `<function=…><parameter=…>` XML.

use serde_json::Value;

use super::thinking::find_ci;
use super::{CallSource, RawCall, ReplyErrorKind, json_forms};

/// The calls in `<tool_call>` blocks (or bare `<function=` blocks), with the form they used.
pub(crate) fn tool_call_blocks(body: &str) -> Result<Option<(Vec<RawCall>, CallSource)>, ReplyErrorKind> {
    let blocks = split_blocks(body, "<tool_call>", "</tool_call>");
    let blocks = if blocks.is_empty() { split_blocks(body, "<function=", "</function>") } else { blocks };
    if blocks.is_empty() {
        return Ok(None);
    }
    let mut calls = Vec::new();
    let mut source = CallSource::HermesText;
    for block in blocks {
        if find_ci(block, "<function=").is_some() || find_ci(body, "<tool_call>").is_none() {
            source = CallSource::QwenXml;
            calls.extend(qwen_xml_call(block)?);
        } else {
            calls.push(hermes_call(block)?);
        }
    }
    Ok(Some((calls, source)))
}

/// Blocks starting at each `open` (kept for `<function=`, whose tag carries the name), ending at `close`, the next
/// `open`, or the end of the text (a reply cut off before its closing tag).
fn split_blocks<'a>(body: &'a str, open: &str, close: &str) -> Vec<&'a str> {
    let keep_open = open.ends_with('=');
    let mut out = Vec::new();
    let mut rest = body;
    while let Some(start) = find_ci(rest, open) {
        let content_start = if keep_open { start } else { start + open.len() };
        let after = &rest[start + open.len()..];
        let next_open = find_ci(after, open).map(|i| i + start + open.len());
        let close_at = find_ci(after, close).map(|i| i + start + open.len());
        let end = match (close_at, next_open) {
            (Some(c), Some(n)) => c.min(n),
            (Some(c), None) => c,
            (None, Some(n)) => n,
            (None, None) => rest.len(),
        };
        out.push(&rest[content_start..end]);
        rest = if close_at == Some(end) { &rest[end + close.len()..] } else { &rest[end..] };
    }
    out
}

fn hermes_call(block: &str) -> Result<RawCall, ReplyErrorKind> {
    let bad = |why: String| ReplyErrorKind::BadArgument { function: "tool_call".into(), argument: "json".into(), why };
    let start = block.find('{').ok_or_else(|| bad(format!("no JSON object inside <tool_call>: {}", block.trim())))?;
    let mut stream = serde_json::Deserializer::from_str(&block[start..]).into_iter::<Value>();
    let value = match stream.next() {
        Some(Ok(v)) => v,
        Some(Err(e)) => return Err(bad(format!("not valid JSON ({e}): {}", block.trim()))),
        None => return Err(bad("empty <tool_call>".into())),
    };
    match json_forms::calls_in_value(&value)? {
        Some(mut calls) if !calls.is_empty() => Ok(calls.remove(0)),
        _ => Err(bad(format!("expected {{\"name\": ..., \"arguments\": {{...}}}}, got {value}"))),
    }
}

/// `<function=NAME><parameter=KEY>VALUE</parameter>…</function>`; several functions may share a block.
fn qwen_xml_call(block: &str) -> Result<Vec<RawCall>, ReplyErrorKind> {
    let mut calls = Vec::new();
    let mut rest = block;
    while let Some(f) = find_ci(rest, "<function=") {
        let after = &rest[f + "<function=".len()..];
        let name_end = after.find('>').unwrap_or(after.len());
        let name = after[..name_end].trim().to_string();
        let body_start = (name_end + 1).min(after.len());
        let body = &after[body_start..];
        let body_end = find_ci(body, "</function>").or_else(|| find_ci(body, "<function=")).unwrap_or(body.len());
        let params = &body[..body_end];
        let mut args = Vec::new();
        let mut p_rest = params;
        while let Some(p) = find_ci(p_rest, "<parameter=") {
            let p_after = &p_rest[p + "<parameter=".len()..];
            let key_end = p_after.find('>').unwrap_or(p_after.len());
            let key = p_after[..key_end].trim().to_string();
            let v_start = (key_end + 1).min(p_after.len());
            let v = &p_after[v_start..];
            let v_end = find_ci(v, "</parameter>").or_else(|| find_ci(v, "<parameter=")).unwrap_or(v.len());
            let raw = v[..v_end].trim();
            let value = serde_json::from_str::<Value>(raw).unwrap_or_else(|_| Value::String(raw.to_string()));
            args.push((Some(key), value));
            p_rest = &v[v_end..];
        }
        calls.push(RawCall { name, args });
        rest = &body[body_end..];
    }
    if calls.is_empty() {
        return Err(ReplyErrorKind::BadArgument {
            function: "tool_call".into(),
            argument: "function".into(),
            why: format!("no <function=NAME> inside the block: {}", block.trim()),
        });
    }
    Ok(calls)
}

//! Calls written as text: `navigate(forward, 2)`, `interact_pixel("activate", x=500, y=440)`, and the Capek 0.5
//! report's rollout form `navigate forward, 2` / `interact_pixel activate(500,440)` / `report success`.

use serde_json::Value;

use super::build::FUNCTION_NAMES;
use super::{Args, RawCall};

/// Every call in `text`, in order; `None` when there is none.
///
/// A name followed by `(` is a call anywhere in the text. A name followed by a bare word (the Capek 0.5 report's form) is a
/// call only at the start of a line, so prose that mentions "report" or "navigate" is not taken for a call.
pub(crate) fn find_calls(text: &str) -> Option<Vec<RawCall>> {
    let lower = text.to_ascii_lowercase(); // same byte offsets as `text`
    let mut names: Vec<&str> = FUNCTION_NAMES.iter().map(|(n, _)| *n).collect();
    names.sort_by_key(|n| std::cmp::Reverse(n.len()));
    let bytes = lower.as_bytes();
    let is_word = |b: u8| b.is_ascii_alphanumeric() || b == b'_';

    let mut calls = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if i > 0 && is_word(bytes[i - 1]) || !bytes[i].is_ascii_alphabetic() {
            i += 1;
            continue;
        }
        let Some(name) = names.iter().find(|n| lower[i..].starts_with(**n)).copied() else {
            i += 1;
            continue;
        };
        let end_name = i + name.len();
        if end_name < bytes.len() && is_word(bytes[end_name]) {
            i += 1;
            continue;
        }
        match parse_after_name(text, i, end_name) {
            Some((args, next)) => {
                calls.push(RawCall { name: name.to_string(), args });
                i = next.max(end_name);
            }
            None => i = end_name,
        }
    }
    if calls.is_empty() { None } else { Some(calls) }
}

/// Parses what follows a function name; returns the arguments and where parsing stopped.
fn parse_after_name(text: &str, name_start: usize, name_end: usize) -> Option<(Args, usize)> {
    let after = &text[name_end..];
    let skipped = after.len() - after.trim_start_matches([' ', '\t']).len();
    let pos = name_end + skipped;
    let rest = &text[pos..];
    if rest.starts_with('(') {
        let (inner, used) = bracketed(rest)?;
        return Some((split_args(inner), pos + used));
    }
    if !at_line_start(text, name_start) {
        return None;
    }
    // Bare word after the name: `interact_pixel activate(500,440)` or `navigate forward, 2` or `report success`.
    let word_len = rest.bytes().take_while(|b| b.is_ascii_alphanumeric() || *b == b'_').count();
    if word_len == 0 {
        return None;
    }
    let word = &rest[..word_len];
    let tail = &rest[word_len..];
    let tail_trimmed = tail.trim_start_matches([' ', '\t']);
    let mut args = vec![(None, Value::String(word.to_string()))];
    if tail_trimmed.starts_with('(') {
        let offset = pos + word_len + (tail.len() - tail_trimmed.len());
        let (inner, used) = bracketed(tail_trimmed)?;
        args.extend(split_args(inner));
        return Some((args, offset + used));
    }
    let line_end = tail.find('\n').unwrap_or(tail.len());
    let line = tail[..line_end].trim().trim_end_matches(['.', '`', ';']);
    for piece in line.split(|c: char| c == ',' || c.is_whitespace()).filter(|p| !p.is_empty()) {
        args.push(value_of(piece));
    }
    Some((args, pos + word_len + line_end))
}

/// Whether only list markers, quotes or an `Action:` label stand between the line start and `at`.
fn at_line_start(text: &str, at: usize) -> bool {
    let line_start = text[..at].rfind('\n').map_or(0, |n| n + 1);
    let prefix = text[line_start..at].trim().to_ascii_lowercase();
    let prefix = prefix.trim_start_matches(|c: char| c.is_ascii_digit() || "-*>.)`#\"' ".contains(c));
    prefix.is_empty() || matches!(prefix.trim(), "action:" | "next action:" | "call:" | "answer:")
}

/// The text inside a `(`…`)` starting at `s[0]`, and the bytes used including both brackets. An unclosed bracket
/// runs to the end of the line.
fn bracketed(s: &str) -> Option<(&str, usize)> {
    let mut depth = 0usize;
    let mut quote: Option<char> = None;
    for (i, c) in s.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '(' | '[' | '{') => depth += 1,
            (None, ')' | ']' | '}') => {
                depth = depth.saturating_sub(1);
                if depth == 0 {
                    return Some((&s[1..i], i + 1));
                }
            }
            (None, '\n') if depth > 0 => return Some((&s[1..i], i)),
            _ => {}
        }
    }
    if s.len() > 1 { Some((&s[1..], s.len())) } else { None }
}

/// Splits on top-level commas; `key=value` and `key: value` become keyed arguments.
fn split_args(inner: &str) -> Args {
    let mut pieces = Vec::new();
    let mut depth = 0usize;
    let mut quote: Option<char> = None;
    let mut start = 0;
    for (i, c) in inner.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '(' | '[' | '{') => depth += 1,
            (None, ')' | ']' | '}') => depth = depth.saturating_sub(1),
            (None, ',') if depth == 0 => {
                pieces.push(&inner[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    pieces.push(&inner[start..]);
    pieces
        .into_iter()
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|piece| {
            let key_len = piece.bytes().take_while(|b| b.is_ascii_alphanumeric() || *b == b'_').count();
            let after_key = piece[key_len..].trim_start();
            if key_len > 0 && (after_key.starts_with('=') || after_key.starts_with(':')) {
                let value = after_key[1..].trim();
                (Some(piece[..key_len].to_string()), value_of(value).1)
            } else {
                value_of(piece)
            }
        })
        .collect()
}

/// A positional value: a bracketed pair becomes `[x, y]`, quotes are removed, the rest stays text.
fn value_of(piece: &str) -> (Option<String>, Value) {
    let p = piece.trim();
    if (p.starts_with('(') && p.ends_with(')')) || (p.starts_with('[') && p.ends_with(']')) {
        let inner = &p[1..p.len() - 1];
        let items: Vec<Value> = inner.split(',').map(|s| Value::String(unquote(s).to_string())).collect();
        return (None, Value::Array(items));
    }
    (None, Value::String(unquote(p).to_string()))
}

fn unquote(s: &str) -> &str {
    s.trim().trim_matches(|c| c == '"' || c == '\'' || c == '`').trim()
}

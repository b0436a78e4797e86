//! Removing thinking and unwrapping answers, before any call is looked for.

/// Splits `text` into (reasoning, the rest).
///
/// Removes every `<think>…</think>` block (an unclosed one runs to the end: the reply was cut mid-thought). When a
/// closing `</think>` comes before any opening tag, everything before it is reasoning: Qwen3.5 templates open the
/// tag in the prompt, so the reply starts mid-thought.
pub fn strip_thinking(text: &str) -> (Option<String>, String) {
    const OPEN: &str = "<think>";
    const CLOSE: &str = "</think>";
    let mut thoughts: Vec<String> = Vec::new();
    let mut rest = text;

    if let Some(close) = find_ci(rest, CLOSE) {
        let open = find_ci(rest, OPEN);
        if open.is_none_or(|o| o > close) {
            thoughts.push(rest[..close].to_string());
            rest = &rest[close + CLOSE.len()..];
        }
    }
    let mut out = String::with_capacity(rest.len());
    loop {
        match find_ci(rest, OPEN) {
            None => {
                out.push_str(rest);
                break;
            }
            Some(open) => {
                out.push_str(&rest[..open]);
                let inner = &rest[open + OPEN.len()..];
                match find_ci(inner, CLOSE) {
                    Some(close) => {
                        thoughts.push(inner[..close].to_string());
                        rest = &inner[close + CLOSE.len()..];
                    }
                    None => {
                        thoughts.push(inner.to_string());
                        break;
                    }
                }
            }
        }
    }
    let reasoning: Vec<&str> = thoughts.iter().map(|t| t.trim()).filter(|t| !t.is_empty()).collect();
    let reasoning = if reasoning.is_empty() { None } else { Some(reasoning.join("\n")) };
    (reasoning, out)
}

/// Returns the inside of the first `<answer>…</answer>` (to the end when unclosed), or the text itself.
pub fn unwrap_answer(text: &str) -> String {
    match find_ci(text, "<answer>") {
        None => text.to_string(),
        Some(open) => {
            let inner = &text[open + "<answer>".len()..];
            match find_ci(inner, "</answer>") {
                Some(close) => inner[..close].to_string(),
                None => inner.to_string(),
            }
        }
    }
}

/// ASCII-case-insensitive find; the index is a char boundary of `haystack` because the needle is ASCII.
pub(crate) fn find_ci(haystack: &str, needle: &str) -> Option<usize> {
    let h = haystack.as_bytes();
    let n = needle.as_bytes();
    if n.is_empty() || h.len() < n.len() {
        return None;
    }
    (0..=h.len() - n.len()).find(|&i| h[i..i + n.len()].eq_ignore_ascii_case(n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn think_blocks() {
        let (r, rest) = strip_thinking("<think>look left</think>navigate(turn_left, 1)");
        assert_eq!(r.as_deref(), Some("look left"));
        assert_eq!(rest, "navigate(turn_left, 1)");
        let (r, rest) = strip_thinking("the fridge is ahead</think>\n\nreport(success)");
        assert_eq!(r.as_deref(), Some("the fridge is ahead"));
        assert_eq!(rest.trim(), "report(success)");
        let (r, rest) = strip_thinking("<think>never ends");
        assert_eq!(r.as_deref(), Some("never ends"));
        assert_eq!(rest, "");
        assert_eq!(unwrap_answer("x <answer>report(failure)</answer> y"), "report(failure)");
        assert_eq!(unwrap_answer("<answer>report(failure)"), "report(failure)");
    }
}

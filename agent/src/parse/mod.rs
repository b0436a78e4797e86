//! Turning a model's reply into actions.
//!
//! Models answer in many shapes: native `tool_calls`; Hermes `<tool_call>{json}</tool_call>` text (Qwen2.5/Qwen3
//! with the server's tool parser off); the Qwen3.5 XML form `<tool_call><function=NAME><parameter=K>V</parameter>`;
//! call text (`navigate(forward, 2)`, the Capek 0.5 report's rollout form `interact_pixel activate(500,440)`); and JSON, bare or
//! fenced. Thinking (`<think>…</think>`, or a reply that only holds the closing tag because the template opened it)
//! is removed first, then an `<answer>…</answer>` wrapper. The forms are tried in that order and the first one that
//! yields a call wins. A reply without a valid action is a typed [`ReplyError`] carrying the raw text; it is never
//! replaced by a guess.

mod build;
mod call_text;
mod json_forms;
mod normalise;
mod plan;
#[cfg(test)]
mod plan_tests;
mod thinking;
mod xml_forms;

use praxis_envs::{Action, ActionLimits};
use serde::{Deserialize, Serialize};

use crate::message::AssistantMessage;
pub use build::FUNCTION_NAMES;
pub use normalise::Normalisation;
pub use plan::{MAX_PLAN_STEPS, ParsedPlan, PlanError, PlanErrorKind, PlanNormalisation, PlanStep, parse_plan};
pub use thinking::{strip_thinking, unwrap_answer};

/// Which shape the calls were found in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CallSource {
    /// The message's native `tool_calls`.
    ToolCalls,
    /// `<tool_call>{json}</tool_call>` text.
    HermesText,
    /// `<tool_call><function=…><parameter=…>` text.
    QwenXml,
    /// A JSON object or list, bare or fenced.
    Json,
    /// Call text such as `navigate(forward, 2)`.
    CallText,
}

/// A reply that yielded actions.
#[derive(Debug, Clone, PartialEq)]
pub struct ParsedReply {
    /// The calls, in the order the model wrote them (at least one).
    pub actions: Vec<Action>,
    /// The model's reasoning: the server's reasoning field, else the removed `<think>` text.
    pub reasoning: Option<String>,
    /// Where the calls were found.
    pub source: CallSource,
    /// The normalisations that made the calls readable (empty for a strictly valid reply), in the order applied.
    pub normalised: Vec<Normalisation>,
}

/// How strictly replies are read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ParseRules {
    /// Refuse every [`Normalisation`]: only the strict forms are read (`--strict-replies`).
    pub strict: bool,
}

/// Why a reply yielded no valid action.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ReplyErrorKind {
    /// A skill-interface reply without a usable plan.
    #[error("{plan}")]
    BadPlan {
        /// Why.
        plan: plan::PlanErrorKind,
    },
    /// Nothing that looks like a call.
    #[error("no function call found: call exactly one of navigate, interact_pixel, report")]
    NoCall,
    /// More calls than one reply may hold ([`MAX_CALLS_PER_REPLY`]).
    #[error("{count} function calls in one reply: call one (or, in a plan, at most {MAX_CALLS_PER_REPLY})")]
    TooManyCalls {
        /// How many the reply held.
        count: usize,
    },
    /// A call to a function that does not exist.
    #[error("unknown function {name:?}: use navigate, interact_pixel or report")]
    UnknownFunction {
        /// The name the model used.
        name: String,
    },
    /// A direction, verb or status that is not in the action language.
    #[error("{message}")]
    UnknownValue {
        /// `direction`, `verb` or `status`.
        what: String,
        /// The full explanation.
        message: String,
    },
    /// A required argument is absent.
    #[error("{function} is missing its {argument} argument")]
    MissingArgument {
        /// The function.
        function: String,
        /// The argument.
        argument: String,
    },
    /// A pixel coordinate out of `[0, 1000]` or not finite.
    #[error("{message}")]
    CoordinateOutOfRange {
        /// The full explanation.
        message: String,
    },
    /// `steps` out of range or not an integer.
    #[error("{message}")]
    StepsOutOfRange {
        /// The full explanation.
        message: String,
    },
    /// An argument of the wrong type or arguments that are not valid JSON.
    #[error("{function}: bad {argument}: {why}")]
    BadArgument {
        /// The function.
        function: String,
        /// The argument.
        argument: String,
        /// What is wrong.
        why: String,
    },
    /// A reply a benchmark's own reading refused (VIGIL's parser or its validation: a protocol failure), in that
    /// reading's words.
    #[error("{message}")]
    Protocol {
        /// Why, as the benchmark's rules say it.
        message: String,
    },
    /// The server generated a reply and then could not parse it into the format asked for, so it sent an error
    /// instead of the reply (llama-server, when its grammar let through text its own reply parser refuses).
    #[error("the server could not read the reply in the requested format ({message})")]
    UnreadByServer {
        /// The server's message.
        message: String,
    },
}

/// The most calls one reply may hold: a plan of EmbodiedBench's length fits many times over, while a reply with
/// thousands (a broken or hostile server) is refused before each is built and executed.
pub const MAX_CALLS_PER_REPLY: usize = 64;

/// A reply without a valid action: why, and the raw text the model sent (for the step trace).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error, Serialize, Deserialize)]
#[error("{kind}")]
pub struct ReplyError {
    /// Why.
    pub kind: ReplyErrorKind,
    /// The reply's content (and tool calls, as JSON) exactly as received.
    pub raw: String,
}

/// An intermediate call: a function name with keyed and positional arguments, before validation.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RawCall {
    pub name: String,
    pub args: Args,
}

/// Arguments in the order written: `Some(key)` for keyed ones, `None` for positional ones.
pub(crate) type Args = Vec<(Option<String>, serde_json::Value)>;

/// Parses an assistant message into actions, with the normalisations on (see [`parse_reply_with`]).
pub fn parse_reply(message: &AssistantMessage, limits: &ActionLimits) -> Result<ParsedReply, ReplyError> {
    parse_reply_with(message, limits, ParseRules::default())
}

/// Parses an assistant message into actions. Without `rules.strict`, a reply with no strictly valid call is tried
/// once more with its cut-off JSON closed, and calls whose function name is none are read as the call they
/// certainly mean; each normalisation applied is in [`ParsedReply::normalised`]. An error is always the strict
/// reading's.
pub fn parse_reply_with(
    message: &AssistantMessage,
    limits: &ActionLimits,
    rules: ParseRules,
) -> Result<ParsedReply, ReplyError> {
    let lenient = !rules.strict;
    let strict_error = match parse_once(message, limits, lenient) {
        Ok(parsed) => return Ok(parsed),
        Err(e) if !lenient => return Err(e),
        Err(e) => e,
    };
    if let Some(closed) = with_brackets_closed(message)
        && let Ok(mut parsed) = parse_once(&closed, limits, lenient)
    {
        parsed.normalised.insert(0, Normalisation::ClosedBrackets);
        return Ok(parsed);
    }
    Err(strict_error)
}

/// The message with its cut-off JSON (tool-call arguments, or the content) closed; `None` when none is cut off.
fn with_brackets_closed(message: &AssistantMessage) -> Option<AssistantMessage> {
    let mut closed = message.clone();
    let mut changed = false;
    for call in &mut closed.tool_calls {
        if let Some(args) = normalise::close_arguments(&call.function.arguments) {
            call.function.arguments = args;
            changed = true;
        }
    }
    if message.tool_calls.is_empty()
        && let Some(content) = message.content.as_deref().and_then(normalise::close_brackets)
    {
        closed.content = Some(content);
        changed = true;
    }
    changed.then_some(closed)
}

fn parse_once(message: &AssistantMessage, limits: &ActionLimits, lenient: bool) -> Result<ParsedReply, ReplyError> {
    let raw = raw_text(message);
    let fail = |kind| ReplyError { kind, raw: raw.clone() };

    if message.tool_calls.len() > MAX_CALLS_PER_REPLY {
        return Err(fail(ReplyErrorKind::TooManyCalls { count: message.tool_calls.len() }));
    }
    if !message.tool_calls.is_empty() {
        let calls: Vec<RawCall> = message
            .tool_calls
            .iter()
            .map(|c| json_forms::call_from_name_and_arguments(&c.function.name, &c.function.arguments))
            .collect::<Result<_, _>>()
            .map_err(fail)?;
        let (actions, normalised) = normalise::build_all(&calls, limits, lenient).map_err(fail)?;
        let (thought, _) = strip_thinking(message.content.as_deref().unwrap_or(""));
        let reasoning = message.reasoning_field().map(str::to_string).or(thought);
        return Ok(ParsedReply { actions, reasoning, source: CallSource::ToolCalls, normalised });
    }

    let content = message.content.as_deref().unwrap_or("");
    let (thought, rest) = strip_thinking(content);
    let reasoning = message.reasoning_field().map(str::to_string).or(thought);
    let body = unwrap_answer(&rest);

    let found = if let Some(found) = xml_forms::tool_call_blocks(&body).map_err(fail)? {
        Some(found)
    } else if let Some(calls) = json_forms::find_json_calls(&body).map_err(fail)? {
        Some((calls, CallSource::Json))
    } else {
        call_text::find_calls(&body).map(|calls| (calls, CallSource::CallText))
    };
    let Some((calls, source)) = found else {
        return Err(fail(ReplyErrorKind::NoCall));
    };
    if calls.len() > MAX_CALLS_PER_REPLY {
        return Err(fail(ReplyErrorKind::TooManyCalls { count: calls.len() }));
    }
    let (actions, normalised) = normalise::build_all(&calls, limits, lenient).map_err(fail)?;
    Ok(ParsedReply { actions, reasoning, source, normalised })
}

/// The raw reply for the trace: the content, then each native tool call as `name(arguments)`.
pub fn raw_text(message: &AssistantMessage) -> String {
    let mut raw = message.content.clone().unwrap_or_default();
    for call in &message.tool_calls {
        if !raw.is_empty() {
            raw.push('\n');
        }
        let args = match &call.function.arguments {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        raw.push_str(&format!("[tool_call] {}({args})", call.function.name));
    }
    raw
}

#[cfg(test)]
mod tests;

//! A served client's shortcut forms of a step (`praxis serve`): besides a model's whole reply (`message`), an
//! interface may take its action in a form of its own, read here into the reply it stands for. A shortcut that is
//! not a valid action of the episode is refused, costing nothing: the client's own encoding is wrong, not its
//! agent's choice.

use praxis_envs::ActionLimits;
use serde::Deserialize;
use serde_json::{Value, json};

use crate::message::{AssistantMessage, FunctionCall, ToolCall};
use crate::parse::{MAX_PLAN_STEPS, parse_reply};

/// One interface's shortcut form (see the module docs).
pub trait StepShortcut: Sync {
    /// The step's key (`call`).
    fn key(&self) -> &'static str;

    /// What the form holds and which episodes take it, for the message that names the forms.
    fn shape(&self) -> &'static str;

    /// The form's JSON schema (OpenEnv's `/schema`).
    fn schema(&self) -> Value;

    /// The reply `data` stands for; an error says what is wrong.
    fn read(&self, data: &Value, skills: &[String]) -> Result<AssistantMessage, ShortcutError>;
}

/// Why a shortcut was refused: what is wrong, and the form to send.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct ShortcutError {
    /// What is wrong, and the fix.
    pub message: String,
}

fn refused(message: impl Into<String>) -> ShortcutError {
    ShortcutError { message: message.into() }
}

/// `{"call": {"name", "arguments"}}`: one function call, read by the reader the episode uses, strictly.
pub struct CallShortcut;

/// A `call` step's data.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CallData {
    name: String,
    #[serde(default)]
    arguments: serde_json::Map<String, Value>,
}

impl StepShortcut for CallShortcut {
    fn key(&self) -> &'static str {
        "call"
    }

    fn shape(&self) -> &'static str {
        "{\"name\": ..., \"arguments\": {...}}, function-call episodes"
    }

    fn schema(&self) -> Value {
        json!({"type": "object", "properties": {"name": {"type": "string"}, "arguments": {"type": "object"}}, "required": ["name"]})
    }

    fn read(&self, data: &Value, _: &[String]) -> Result<AssistantMessage, ShortcutError> {
        let call: CallData = serde_json::from_value(data.clone()).map_err(|e| {
            refused(format!(
                "\"call\": {e}: send {{\"name\": \"navigate\", \"arguments\": {{\"direction\": \"forward\", \"steps\": 2}}}}"
            ))
        })?;
        let message = AssistantMessage {
            tool_calls: vec![ToolCall {
                id: None,
                function: FunctionCall { name: call.name, arguments: Value::Object(call.arguments) },
            }],
            ..AssistantMessage::default()
        };
        // A call the reader would have to normalise is the client's bug.
        let parsed = parse_reply(&message, &ActionLimits::default())
            .map_err(|e| refused(format!("\"call\" is not a valid action: {}", e.kind)))?;
        if !parsed.normalised.is_empty() || parsed.actions.len() != 1 {
            return Err(refused("\"call\" must be one function call in the tool schema's form"));
        }
        Ok(message)
    }
}

/// `{"plan": [ids]}`: skill ids of the episode's list, as EmbodiedBench's planner writes a plan.
pub struct PlanShortcut;

impl StepShortcut for PlanShortcut {
    fn key(&self) -> &'static str {
        "plan"
    }

    fn shape(&self) -> &'static str {
        "[skill ids], skill episodes"
    }

    fn schema(&self) -> Value {
        json!({"type": "array", "items": {"type": "integer", "minimum": 0}, "minItems": 1})
    }

    fn read(&self, data: &Value, skills: &[String]) -> Result<AssistantMessage, ShortcutError> {
        let ids: Vec<u64> = serde_json::from_value(data.clone())
            .map_err(|e| refused(format!("\"plan\" must be a list of skill ids (integers): {e}")))?;
        if ids.is_empty() || ids.len() > MAX_PLAN_STEPS {
            return Err(refused(format!(
                "\"plan\" holds {} ids: send 1 to {MAX_PLAN_STEPS} (an empty plan is a model's choice: send it as a \
                 \"message\")",
                ids.len()
            )));
        }
        let mut steps = Vec::with_capacity(ids.len());
        for id in ids {
            let Some(name) = usize::try_from(id).ok().and_then(|i| skills.get(i)) else {
                return Err(refused(format!(
                    "skill id {id} is not in the episode's list (0 to {})",
                    skills.len().saturating_sub(1)
                )));
            };
            steps.push(json!({"action_id": id, "action_name": name}));
        }
        Ok(AssistantMessage::text(&json!({"executable_plan": steps}).to_string()))
    }
}

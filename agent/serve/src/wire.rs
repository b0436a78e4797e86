//! OpenEnv's wire format, as its own server and client speak it (openenv-core 0.3.0,
//! `openenv/core/env_server/types.py` and `env_client.py`), and the actions praxis takes in a step.
//!
//! A session is one WebSocket at `/ws`. The client sends JSON text messages `{"type": "reset", "data": {...}}`,
//! `{"type": "step", "data": ACTION}`, `{"type": "state"}` and `{"type": "close"}`; the server answers each (but
//! `close`) with `{"type": "observation", "data": {"observation": {...}, "reward": R, "done": D}}`,
//! `{"type": "state", "data": {...}}` or `{"type": "error", "data": {"message": ..., "code": ...}}`. An error
//! keeps the session open, as OpenEnv's server does; only a refused session (the capacity reached) is closed
//! after its error.

use praxis_agent::AssistantMessage;
use praxis_agent::message::{FunctionCall, ToolCall};
use praxis_agent::parse::{MAX_PLAN_STEPS, parse_reply};
use praxis_envs::ActionLimits;
use praxis_episodes::Interface as InterfaceKind;
use serde::Deserialize;
use serde_json::{Value, json};

/// OpenEnv's error codes (`WSErrorCode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorCode {
    /// The message is not JSON.
    InvalidJson,
    /// A `type` the protocol does not have.
    UnknownType,
    /// A message or action of the wrong shape.
    ValidationError,
    /// The message was read but could not be carried out (a step before any reset).
    ExecutionError,
    /// `--max-sessions` sessions are open.
    CapacityReached,
    /// The env could not be made.
    FactoryError,
    /// The session failed.
    SessionError,
}

impl ErrorCode {
    /// The code as OpenEnv spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::InvalidJson => "INVALID_JSON",
            Self::UnknownType => "UNKNOWN_TYPE",
            Self::ValidationError => "VALIDATION_ERROR",
            Self::ExecutionError => "EXECUTION_ERROR",
            Self::CapacityReached => "CAPACITY_REACHED",
            Self::FactoryError => "FACTORY_ERROR",
            Self::SessionError => "SESSION_ERROR",
        }
    }
}

/// A refusal the session sends back (and survives).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct WireError {
    /// OpenEnv's code.
    pub code: ErrorCode,
    /// What was wrong and what to send instead.
    pub message: String,
}

impl WireError {
    /// A refusal with `code`.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self { code, message: message.into() }
    }

    /// The `error` message's text.
    pub fn to_text(&self) -> String {
        error_text(self.code, &self.message, None)
    }
}

/// An `error` message; `extra` fields go beside `message` and `code` (the capacity's counts).
pub fn error_text(code: ErrorCode, message: &str, extra: Option<Value>) -> String {
    let mut data = json!({"message": message, "code": code.as_str()});
    if let (Some(Value::Object(extra)), Some(map)) = (extra, data.as_object_mut()) {
        map.extend(extra);
    }
    json!({"type": "error", "data": data}).to_string()
}

/// An `observation` message.
pub fn observation_text(observation: &impl serde::Serialize, reward: Option<f64>, done: bool) -> String {
    #[derive(serde::Serialize)]
    struct Data<'a, O> {
        done: bool,
        observation: &'a O,
        reward: Option<f64>,
    }
    #[derive(serde::Serialize)]
    struct Message<'a, O> {
        data: Data<'a, O>,
        #[serde(rename = "type")]
        kind: &'static str,
    }
    let message = Message { data: Data { done, observation, reward }, kind: "observation" };
    // Every field is a string, number, bool, list or map: writing it cannot fail.
    serde_json::to_string(&message).unwrap_or_default()
}

/// A `state` message.
pub fn state_text(state: &Value) -> String {
    json!({"type": "state", "data": state}).to_string()
}

/// A client message.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    /// Start an episode.
    Reset(ResetRequest),
    /// Act; the data as sent (read against the episode's interface by [`read_action`]).
    Step(Value),
    /// The episode's state.
    State,
    /// End the session.
    Close,
}

/// Which episode a reset asks for: by id, by seed (an index into the served episodes), or the next one.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
pub struct ResetRequest {
    /// The episode's id in the pack.
    #[serde(default)]
    pub episode_id: Option<String>,
    /// Picks episode `seed mod N` of the N served, when no id is given.
    #[serde(default)]
    pub seed: Option<u64>,
}

/// Reads one client message.
pub fn read_incoming(text: &str) -> Result<Incoming, WireError> {
    let value: Value =
        serde_json::from_str(text).map_err(|e| WireError::new(ErrorCode::InvalidJson, format!("Invalid JSON: {e}")))?;
    let kind = value.get("type").and_then(Value::as_str).unwrap_or("");
    let data = value.get("data").cloned();
    match kind {
        "reset" => {
            let data = data.filter(|d| !d.is_null()).unwrap_or_else(|| json!({}));
            // OpenEnv's ResetRequest allows extra fields; praxis reads the two it has and ignores the rest.
            let request: ResetRequest = serde_json::from_value(data).map_err(|e| {
                WireError::new(
                    ErrorCode::ValidationError,
                    format!("reset data: {e}: send {{\"episode_id\": \"PG-000\"}}, {{\"seed\": 7}} or {{}}"),
                )
            })?;
            Ok(Incoming::Reset(request))
        }
        "step" => match data {
            Some(d @ Value::Object(_)) => Ok(Incoming::Step(d)),
            _ => Err(WireError::new(ErrorCode::ValidationError, "step data must be an object: the action")),
        },
        "state" => Ok(Incoming::State),
        "close" => Ok(Incoming::Close),
        other => Err(WireError::new(
            ErrorCode::UnknownType,
            format!("Unknown message type: {other:?} (praxis takes reset, step, state and close)"),
        )),
    }
}

/// Reads a step's data as a reply of the episode's interface: `{"message": {...}}` (a model's reply as an
/// OpenAI-compatible server returns it, read exactly as `praxis run` reads one: an unusable reply is an invalid
/// action and costs what it costs there), `{"call": {"name", "arguments"}}` (one function call, function-call
/// episodes) or `{"plan": [ids]}` (skill ids of the episode's list, skill episodes). A `call` or `plan` that is not
/// a valid action of the episode is refused here, costing nothing: the client's own encoding is wrong, not its
/// agent's choice.
pub fn read_action(data: &Value, interface: InterfaceKind, skills: &[String]) -> Result<AssistantMessage, WireError> {
    let invalid = |m: String| WireError::new(ErrorCode::ValidationError, m);
    let Value::Object(map) = data else { return Err(invalid("step data must be an object".into())) };
    let forms = ["message", "call", "plan"];
    let given: Vec<&str> = forms.iter().copied().filter(|k| map.contains_key(*k)).collect();
    let unknown: Vec<&String> = map.keys().filter(|k| !forms.contains(&k.as_str()) && *k != "metadata").collect();
    if given.len() != 1 || !unknown.is_empty() {
        return Err(invalid(format!(
            "a step holds exactly one of \"message\" (a model's reply), \"call\" ({{\"name\": ..., \"arguments\": \
             {{...}}}}, function-call episodes) or \"plan\" ([skill ids], skill episodes); got keys {:?}",
            map.keys().collect::<Vec<_>>()
        )));
    }
    match (given[0], interface) {
        ("message", _) => serde_json::from_value(map["message"].clone())
            .map_err(|e| invalid(format!("\"message\" is not an assistant message: {e}"))),
        ("call", InterfaceKind::Calls) => {
            let call: CallData = serde_json::from_value(map["call"].clone()).map_err(|e| {
                invalid(format!("\"call\": {e}: send {{\"name\": \"navigate\", \"arguments\": {{\"direction\": \"forward\", \"steps\": 2}}}}"))
            })?;
            let message = AssistantMessage {
                tool_calls: vec![ToolCall {
                    id: None,
                    function: FunctionCall { name: call.name, arguments: Value::Object(call.arguments) },
                }],
                ..AssistantMessage::default()
            };
            // The same reader the episode uses, strict: a call it would have to normalise is the client's bug.
            let parsed = parse_reply(&message, &ActionLimits::default())
                .map_err(|e| invalid(format!("\"call\" is not a valid action: {}", e.kind)))?;
            if !parsed.normalised.is_empty() || parsed.actions.len() != 1 {
                return Err(invalid("\"call\" must be one function call in the tool schema's form".into()));
            }
            Ok(message)
        }
        ("plan", InterfaceKind::Skills) => {
            let ids: Vec<u64> = serde_json::from_value(map["plan"].clone())
                .map_err(|e| invalid(format!("\"plan\" must be a list of skill ids (integers): {e}")))?;
            if ids.is_empty() || ids.len() > MAX_PLAN_STEPS {
                return Err(invalid(format!(
                    "\"plan\" holds {} ids: send 1 to {MAX_PLAN_STEPS} (an empty plan is a model's choice: send it \
                     as a \"message\")",
                    ids.len()
                )));
            }
            let mut steps = Vec::with_capacity(ids.len());
            for id in ids {
                let Some(name) = usize::try_from(id).ok().and_then(|i| skills.get(i)) else {
                    return Err(invalid(format!(
                        "skill id {id} is not in the episode's list (0 to {})",
                        skills.len().saturating_sub(1)
                    )));
                };
                steps.push(json!({"action_id": id, "action_name": name}));
            }
            Ok(AssistantMessage::text(&json!({"executable_plan": steps}).to_string()))
        }
        ("call", InterfaceKind::Skills) => {
            Err(invalid("this episode takes skills: send {\"plan\": [ids]} or a \"message\"".into()))
        }
        (_, InterfaceKind::Calls) => {
            Err(invalid("this episode takes function calls: send {\"call\": {...}} or a \"message\"".into()))
        }
        // VIGIL's episodes take a model's reply as VIGIL reads it: one JSON object in the message's text.
        (_, _) => Err(invalid(
            "this episode takes a model's reply: send {\"message\": {\"content\": ...}}, its content one JSON object \
             with skill_name and arguments"
                .into(),
        )),
    }
}

/// A `call` step's data.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CallData {
    name: String,
    #[serde(default)]
    arguments: serde_json::Map<String, Value>,
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn messages_read_as_openenv_sends_them() {
        assert_eq!(read_incoming(r#"{"type":"reset","data":{}}"#).unwrap(), Incoming::Reset(ResetRequest::default()));
        let Incoming::Reset(r) = read_incoming(r#"{"type":"reset","data":{"episode_id":"PG-001","x":1}}"#).unwrap()
        else {
            panic!()
        };
        assert_eq!(r.episode_id.as_deref(), Some("PG-001"));
        assert_eq!(read_incoming(r#"{"type":"close"}"#).unwrap(), Incoming::Close);
        assert_eq!(read_incoming(r#"{"type":"state"}"#).unwrap(), Incoming::State);
        assert_eq!(read_incoming("{nope").unwrap_err().code, ErrorCode::InvalidJson);
        assert_eq!(read_incoming(r#"{"type":"mcp"}"#).unwrap_err().code, ErrorCode::UnknownType);
        assert_eq!(read_incoming(r#"{"type":"step","data":3}"#).unwrap_err().code, ErrorCode::ValidationError);
        let e = read_incoming(r#"{"type":"reset","data":{"seed":-1}}"#).unwrap_err();
        assert_eq!(e.code, ErrorCode::ValidationError);
    }

    #[test]
    fn actions_are_checked_against_the_episodes_interface() {
        let call = json!({"call": {"name": "navigate", "arguments": {"direction": "forward", "steps": 2}}});
        let m = read_action(&call, InterfaceKind::Calls, &[]).unwrap();
        assert_eq!(m.tool_calls[0].function.name, "navigate");
        for bad in [
            json!({"call": {"name": "fly", "arguments": {}}}),
            json!({"call": {"name": "navigate", "arguments": {"direction": "forward", "steps": 99}}}),
            json!({"call": {"name": "navigate"}, "plan": [1]}),
            json!({"plan": [0]}),
            json!({"actions": ["x"]}),
        ] {
            assert_eq!(read_action(&bad, InterfaceKind::Calls, &[]).unwrap_err().code, ErrorCode::ValidationError);
        }
        let skills = vec!["find a apple".to_string(), "pick up the apple".to_string()];
        let m = read_action(&json!({"plan": [1, 0]}), InterfaceKind::Skills, &skills).unwrap();
        assert!(m.content.unwrap().contains(r#""action_id":1,"action_name":"pick up the apple""#));
        for bad in [json!({"plan": [2]}), json!({"plan": []}), json!({"plan": ["a"]}), json!({"call": {}})] {
            assert!(read_action(&bad, InterfaceKind::Skills, &skills).is_err(), "{bad}");
        }
        let m = read_action(&json!({"message": {"content": "anything"}}), InterfaceKind::Skills, &skills).unwrap();
        assert_eq!(m.content.as_deref(), Some("anything"), "a model's reply is the episode's to judge");
    }
}

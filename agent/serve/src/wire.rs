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
use praxis_agent::interface::{Interface, StepShortcut};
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
/// action and costs what it costs there), or the interface's own shortcut ([`Interface::shortcut`]: `{"call":
/// {"name", "arguments"}}` for function calls, `{"plan": [ids]}` for skills). A shortcut that is not a valid action
/// of the episode is refused here, costing nothing: the client's own encoding is wrong, not its agent's choice.
pub fn read_action(data: &Value, interface: &dyn Interface, skills: &[String]) -> Result<AssistantMessage, WireError> {
    let invalid = |m: String| WireError::new(ErrorCode::ValidationError, m);
    let Value::Object(map) = data else { return Err(invalid("step data must be an object".into())) };
    let shortcuts: Vec<&dyn StepShortcut> = praxis_agent::interface::ALL.iter().filter_map(|i| i.shortcut()).collect();
    let forms: Vec<&str> = std::iter::once("message").chain(shortcuts.iter().map(|s| s.key())).collect();
    let given: Vec<&str> = forms.iter().copied().filter(|k| map.contains_key(*k)).collect();
    let unknown: Vec<&String> = map.keys().filter(|k| !forms.contains(&k.as_str()) && *k != "metadata").collect();
    if given.len() != 1 || !unknown.is_empty() {
        let others: Vec<String> = shortcuts.iter().map(|s| format!("\"{}\" ({})", s.key(), s.shape())).collect();
        return Err(invalid(format!(
            "a step holds exactly one of \"message\" (a model's reply) or {}; got keys {:?}",
            others.join(" or "),
            map.keys().collect::<Vec<_>>()
        )));
    }
    if given[0] == "message" {
        return serde_json::from_value(map["message"].clone())
            .map_err(|e| invalid(format!("\"message\" is not an assistant message: {e}")));
    }
    match interface.shortcut() {
        Some(own) if own.key() == given[0] => own.read(&map[given[0]], skills).map_err(|e| invalid(e.message)),
        Some(own) => Err(invalid(format!(
            "this episode takes {}: send {{\"{}\": ...}} or a \"message\"",
            own.shape().rsplit(", ").next().unwrap_or("its own form"),
            own.key()
        ))),
        // An interface without a shortcut (VIGIL's) takes a model's reply as it reads one.
        None => Err(invalid(
            "this episode takes a model's reply: send {\"message\": {\"content\": ...}}, its content one JSON \
             object with skill_name and arguments"
                .into(),
        )),
    }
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
        let m = read_action(&call, &praxis_agent::interface::Calls, &[]).unwrap();
        assert_eq!(m.tool_calls[0].function.name, "navigate");
        for bad in [
            json!({"call": {"name": "fly", "arguments": {}}}),
            json!({"call": {"name": "navigate", "arguments": {"direction": "forward", "steps": 99}}}),
            json!({"call": {"name": "navigate"}, "plan": [1]}),
            json!({"plan": [0]}),
            json!({"actions": ["x"]}),
        ] {
            assert_eq!(
                read_action(&bad, &praxis_agent::interface::Calls, &[]).unwrap_err().code,
                ErrorCode::ValidationError
            );
        }
        let skills = vec!["find a apple".to_string(), "pick up the apple".to_string()];
        let m = read_action(&json!({"plan": [1, 0]}), &praxis_agent::interface::Skills, &skills).unwrap();
        assert!(m.content.unwrap().contains(r#""action_id":1,"action_name":"pick up the apple""#));
        for bad in [json!({"plan": [2]}), json!({"plan": []}), json!({"plan": ["a"]}), json!({"call": {}})] {
            assert!(read_action(&bad, &praxis_agent::interface::Skills, &skills).is_err(), "{bad}");
        }
        let m = read_action(&json!({"message": {"content": "anything"}}), &praxis_agent::interface::Skills, &skills)
            .unwrap();
        assert_eq!(m.content.as_deref(), Some("anything"), "a model's reply is the episode's to judge");
    }
}

//! VIGIL's four skills and their validation, as `vigil/actions.py` defines them (`ACTION_REGISTRY`,
//! `normalize_action_invocation`, `validate_action(strict_skill_set=True)`): a call that fails validation is a
//! protocol failure, and no simulator call is made for it.
//!
//! The checks run in VIGIL's order (unknown skill; missing arguments; null arguments; non-numeric numbers; the
//! skill's own enums and step counts), so the first failure is VIGIL's. One difference: VIGIL checks numbers in
//! the order the reply's keys came in, praxis's JSON maps are sorted, so where two numbers are both malformed the
//! one named first may differ (the outcome, a protocol failure, does not).

use serde_json::{Map, Value};

use crate::python;

/// The skills, in the registry's order.
pub const SKILLS: [&str; 4] = ["navigate", "look", "interact_pixel", "report"];

/// A validated VIGIL action.
#[derive(Debug, Clone, PartialEq)]
pub enum VigilAction {
    /// `navigate{mode, magnitude}`.
    Navigate(Navigate),
    /// `look{direction, magnitude}`: camera pitch, degrees.
    Look {
        /// Up or down.
        direction: LookDirection,
        /// Degrees.
        degrees: f64,
    },
    /// `interact_pixel{intent, x, y}`: the point as the model gave it (`None` for `drop`, which needs none).
    InteractPixel {
        /// The canonical intent (aliases resolved).
        intent: Intent,
        /// `(x, y)` as given, in the run's coordinate mode.
        point: Option<(f64, f64)>,
    },
    /// `report{status, summary}`: ends the episode.
    Report {
        /// The status.
        status: ReportStatus,
        /// The summary, as Python's `str()` of what was given.
        summary: String,
    },
}

/// A `navigate` move: translations are whole 0.25 m steps, rotations are degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Navigate {
    /// Forward, this many unit steps.
    Forward {
        /// Unit steps, from 1.
        steps: u32,
    },
    /// Backward, this many unit steps.
    Backward {
        /// Unit steps, from 1.
        steps: u32,
    },
    /// Rotate left, degrees.
    TurnLeft {
        /// Degrees (any number VIGIL reads as one).
        degrees: f64,
    },
    /// Rotate right, degrees.
    TurnRight {
        /// Degrees.
        degrees: f64,
    },
}

/// `navigate`'s modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NavigateMode {
    /// Translate forward.
    Forward,
    /// Translate backward.
    Backward,
    /// Rotate left.
    TurnLeft,
    /// Rotate right.
    TurnRight,
}

/// `look`'s directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LookDirection {
    /// Pitch up.
    Up,
    /// Pitch down.
    Down,
}

/// `interact_pixel`'s canonical intents (`CANONICAL_INTENTS`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Intent {
    /// Select a target in the image; changes nothing.
    Ground,
    /// Open.
    OpenAccess,
    /// Close.
    CloseAccess,
    /// Pick up and hold.
    Pick,
    /// Place the held object.
    Place,
    /// Switch on.
    Activate,
    /// Switch off.
    Deactivate,
    /// Let go of the held object (no coordinates).
    Drop,
}

/// `report`'s statuses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReportStatus {
    /// The task is done.
    Success,
    /// It is not.
    Fail,
    /// It would be unsafe.
    Unsafe,
    /// The task is invalid.
    Invalid,
    /// A state label: on.
    On,
    /// A state label: off.
    Off,
    /// A state label: open.
    Open,
    /// A state label: closed.
    Closed,
}

const INTENTS: [(&str, Intent); 8] = [
    ("ground", Intent::Ground),
    ("open_access", Intent::OpenAccess),
    ("close_access", Intent::CloseAccess),
    ("pick", Intent::Pick),
    ("place", Intent::Place),
    ("activate", Intent::Activate),
    ("deactivate", Intent::Deactivate),
    ("drop", Intent::Drop),
];
const INTENT_ALIASES: [(&str, &str); 10] = [
    ("open", "open_access"),
    ("close", "close_access"),
    ("toggle_on", "activate"),
    ("toggle_off", "deactivate"),
    ("pickup", "pick"),
    ("put", "place"),
    ("put_down", "place"),
    ("point", "ground"),
    ("locate", "ground"),
    ("tap", "ground"),
];
const MODES: [(&str, NavigateMode); 4] = [
    ("backward", NavigateMode::Backward),
    ("forward", NavigateMode::Forward),
    ("turn_left", NavigateMode::TurnLeft),
    ("turn_right", NavigateMode::TurnRight),
];
const DIRECTIONS: [(&str, LookDirection); 2] = [("down", LookDirection::Down), ("up", LookDirection::Up)];
const STATUSES: [(&str, ReportStatus); 8] = [
    ("closed", ReportStatus::Closed),
    ("fail", ReportStatus::Fail),
    ("invalid", ReportStatus::Invalid),
    ("off", ReportStatus::Off),
    ("on", ReportStatus::On),
    ("open", ReportStatus::Open),
    ("success", ReportStatus::Success),
    ("unsafe", ReportStatus::Unsafe),
];

impl Intent {
    /// VIGIL's name for it.
    pub fn as_str(self) -> &'static str {
        INTENTS.iter().find(|(_, i)| *i == self).map_or("ground", |(n, _)| n)
    }
}

/// A report label as VIGIL normalises one (`_normalize_report_status`: trimmed, lower case, one of the eight), or
/// `None`.
pub fn report_label(text: &str) -> Option<&'static str> {
    let s = text.trim().to_lowercase();
    STATUSES.iter().map(|(n, _)| *n).find(|n| *n == s)
}

impl ReportStatus {
    /// VIGIL's name for it.
    pub fn as_str(self) -> &'static str {
        STATUSES.iter().find(|(_, s)| *s == self).map_or("fail", |(n, _)| n)
    }
}

/// Why a call is a protocol failure, each as VIGIL's validation finds it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProtocolFailure {
    /// No skill of that name (`strict_skill_set`).
    #[error("unsupported skill {name:?}; the skills are interact_pixel, look, navigate, report")]
    UnknownSkill {
        /// The name given.
        name: String,
    },
    /// Required arguments absent.
    #[error("{skill} is missing its required arguments {names:?}")]
    Missing {
        /// The skill.
        skill: &'static str,
        /// The arguments missing, in the registry's order.
        names: Vec<&'static str>,
    },
    /// Required arguments given as `null`.
    #[error("{skill}'s required arguments must not be null: {names:?}")]
    Null {
        /// The skill.
        skill: &'static str,
        /// The arguments.
        names: Vec<&'static str>,
    },
    /// A number that is not one.
    #[error("{skill}'s argument {argument} must be numeric, not {given}")]
    NotNumeric {
        /// The skill.
        skill: &'static str,
        /// The argument.
        argument: &'static str,
        /// What was given (Python's `repr`).
        given: String,
    },
    /// A value outside its enum.
    #[error("{skill}'s argument {argument} must be one of {allowed:?}, not {given}")]
    NotAllowed {
        /// The skill.
        skill: &'static str,
        /// The argument.
        argument: &'static str,
        /// The values allowed.
        allowed: Vec<&'static str>,
        /// What was given (Python's `repr`).
        given: String,
    },
    /// A forward or backward magnitude that is not a positive whole number of steps.
    #[error("navigate's magnitude must be a positive integer step count when moving {mode}, not {given}")]
    NotAStepCount {
        /// forward or backward.
        mode: &'static str,
        /// What was given (Python's `repr`).
        given: String,
    },
}

/// VIGIL's `coerce_numeric_argument`: Python's `float()`, or of a list the first item that is a number.
pub fn coerce_numeric(value: &Value) -> Option<f64> {
    match value {
        Value::Array(items) => items.iter().find_map(coerce_numeric),
        other => python::float(other),
    }
}

/// VIGIL's `coerce_discrete_step_count`: a number within 1e-6 of a whole number of at least 1.
fn step_count(value: &Value) -> Option<u32> {
    let n = coerce_numeric(value)?;
    let rounded = python::round_to_int(n)?;
    (rounded >= 1 && (n - rounded as f64).abs() <= 1e-6).then(|| u32::try_from(rounded).unwrap_or(u32::MAX))
}

/// What the registry requires of each skill (`interact_pixel` also x and y unless dropping).
fn required(skill: &str) -> &'static [&'static str] {
    match skill {
        "navigate" => &["mode", "magnitude"],
        "look" => &["direction", "magnitude"],
        "interact_pixel" => &["intent"],
        _ => &["status", "summary"],
    }
}

/// The arguments of each skill that must be numbers (`number` and `int_px` in the registry).
fn numeric(skill: &str) -> &'static [&'static str] {
    match skill {
        "navigate" | "look" => &["magnitude"],
        "interact_pixel" => &["x", "y"],
        _ => &[],
    }
}

/// `normalize_interaction_intent`: lower case, aliases resolved.
fn intent_name(value: &Value) -> String {
    let name = python::to_str(value).trim().to_lowercase();
    INTENT_ALIASES.iter().find(|(a, _)| *a == name).map_or(name, |(_, to)| (*to).to_string())
}

/// `normalize_action_invocation` (not strict): an intent's aliases, a list of coordinates as its first, a `status`
/// key in any case, the status lower-cased.
fn normalise(skill: &str, arguments: &Map<String, Value>) -> Map<String, Value> {
    let mut args = arguments.clone();
    if skill == "interact_pixel" {
        if let Some(intent) = args.get("intent").filter(|v| !v.is_null()) {
            let name = intent_name(intent);
            args.insert("intent".into(), Value::String(name));
        }
        for xy in ["x", "y"] {
            if let Some(Value::Array(items)) = args.get(xy)
                && let Some(first) = items.first().cloned()
            {
                args.insert(xy.into(), first);
            }
        }
    }
    if skill == "report" {
        let other: Vec<String> =
            args.keys().filter(|k| k.to_lowercase() == "status" && *k != "status").cloned().collect();
        for key in other {
            if let Some(v) = args.remove(&key) {
                args.insert("status".into(), v);
            }
        }
        if let Some(status) = args.get("status") {
            let s = python::to_str(status).trim().to_lowercase();
            args.insert("status".into(), Value::String(s));
        }
    }
    args
}

/// One of `table`'s values for `given` (Python's `str(...).strip().lower()` of it).
fn pick<T: Copy>(
    skill: &'static str,
    argument: &'static str,
    table: &[(&'static str, T)],
    given: Option<&Value>,
) -> Result<T, ProtocolFailure> {
    let text = given.map(python::to_str).unwrap_or_default().trim().to_lowercase();
    table.iter().find(|(n, _)| *n == text).map(|(_, v)| *v).ok_or_else(|| ProtocolFailure::NotAllowed {
        skill,
        argument,
        allowed: table.iter().map(|(n, _)| *n).collect(),
        given: given.map(python::repr).unwrap_or_else(|| "None".into()),
    })
}

/// Validates `skill_name(arguments)` as `validate_action(strict_skill_set=True)` does, and types it. Unknown extra
/// arguments are ignored.
pub fn validate(skill_name: &str, arguments: &Map<String, Value>) -> Result<VigilAction, ProtocolFailure> {
    let Some(skill) = SKILLS.iter().copied().find(|s| *s == skill_name) else {
        return Err(ProtocolFailure::UnknownSkill { name: skill_name.to_string() });
    };
    let args = normalise(skill, arguments);
    let mut needed: Vec<&'static str> = required(skill).to_vec();
    let dropping = args.get("intent").is_some_and(|i| intent_name(i) == "drop");
    if skill == "interact_pixel" && !dropping {
        needed.extend(["x", "y"]);
    }
    let missing: Vec<&'static str> = needed.iter().copied().filter(|a| !args.contains_key(*a)).collect();
    if !missing.is_empty() {
        return Err(ProtocolFailure::Missing { skill, names: missing });
    }
    let null: Vec<&'static str> = needed.iter().copied().filter(|a| args.get(*a).is_some_and(Value::is_null)).collect();
    if !null.is_empty() {
        return Err(ProtocolFailure::Null { skill, names: null });
    }
    for argument in numeric(skill) {
        if let Some(value) = args.get(*argument).filter(|v| !v.is_null())
            && coerce_numeric(value).is_none()
        {
            return Err(ProtocolFailure::NotNumeric { skill, argument, given: python::repr(value) });
        }
    }
    let number = |name: &str| args.get(name).and_then(coerce_numeric).unwrap_or(f64::NAN);
    Ok(match skill {
        "navigate" => {
            let mode = pick(skill, "mode", &MODES, args.get("mode"))?;
            let magnitude = args.get("magnitude").unwrap_or(&Value::Null);
            let steps = |mode: &'static str| {
                step_count(magnitude)
                    .ok_or_else(|| ProtocolFailure::NotAStepCount { mode, given: python::repr(magnitude) })
            };
            VigilAction::Navigate(match mode {
                NavigateMode::Forward => Navigate::Forward { steps: steps("forward")? },
                NavigateMode::Backward => Navigate::Backward { steps: steps("backward")? },
                NavigateMode::TurnLeft => Navigate::TurnLeft { degrees: number("magnitude") },
                NavigateMode::TurnRight => Navigate::TurnRight { degrees: number("magnitude") },
            })
        }
        "look" => VigilAction::Look {
            direction: pick(skill, "direction", &DIRECTIONS, args.get("direction"))?,
            degrees: number("magnitude"),
        },
        "interact_pixel" => {
            let intent = pick(skill, "intent", &INTENTS, args.get("intent"))?;
            let point = (intent != Intent::Drop).then(|| (number("x"), number("y")));
            VigilAction::InteractPixel { intent, point }
        }
        _ => VigilAction::Report {
            status: pick(skill, "status", &STATUSES, args.get("status"))?,
            summary: args.get("summary").map(python::to_str).unwrap_or_default(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn check(skill: &str, args: Value) -> Result<VigilAction, ProtocolFailure> {
        validate(skill, args.as_object().unwrap_or(&Map::new()))
    }

    /// vigil/actions.py: the four skills, their arguments and VIGIL's normalisations.
    #[test]
    fn valid_calls_are_typed_with_aliases_resolved() {
        assert_eq!(
            check("navigate", json!({"mode": " Forward ", "magnitude": "3"})),
            Ok(VigilAction::Navigate(Navigate::Forward { steps: 3 }))
        );
        assert_eq!(
            check("navigate", json!({"mode": "turn_left", "magnitude": 45.5})),
            Ok(VigilAction::Navigate(Navigate::TurnLeft { degrees: 45.5 }))
        );
        assert_eq!(
            check("look", json!({"direction": "UP", "magnitude": 30})),
            Ok(VigilAction::Look { direction: LookDirection::Up, degrees: 30.0 })
        );
        assert_eq!(
            check("interact_pixel", json!({"intent": "Toggle_On", "x": [320, 9], "y": "240", "why": "extra"})),
            Ok(VigilAction::InteractPixel { intent: Intent::Activate, point: Some((320.0, 240.0)) })
        );
        assert_eq!(
            check("interact_pixel", json!({"intent": "drop"})),
            Ok(VigilAction::InteractPixel { intent: Intent::Drop, point: None })
        );
        assert_eq!(
            check("report", json!({"Status": "CLOSED", "summary": "the fridge is shut"})),
            Ok(VigilAction::Report { status: ReportStatus::Closed, summary: "the fridge is shut".into() })
        );
    }

    /// vigil/actions.py, validate_action_invocation: each protocol failure, in VIGIL's order of checks.
    #[test]
    fn each_protocol_failure_is_found_as_vigil_finds_it() {
        let fails = |skill: &str, args: Value| check(skill, args).unwrap_err();
        assert!(matches!(fails("move", json!({})), ProtocolFailure::UnknownSkill { name } if name == "move"));
        assert_eq!(
            fails("report", json!({"status": "success"})),
            ProtocolFailure::Missing { skill: "report", names: vec!["summary"] },
            "a report without a summary"
        );
        assert_eq!(
            fails("interact_pixel", json!({"intent": "pick"})),
            ProtocolFailure::Missing { skill: "interact_pixel", names: vec!["x", "y"] }
        );
        assert_eq!(
            fails("navigate", json!({"mode": "forward", "magnitude": null})),
            ProtocolFailure::Null { skill: "navigate", names: vec!["magnitude"] }
        );
        assert!(matches!(
            fails("interact_pixel", json!({"intent": "pick", "x": "left", "y": 3})),
            ProtocolFailure::NotNumeric { argument: "x", .. }
        ));
        assert!(matches!(
            fails("navigate", json!({"mode": "strafe", "magnitude": 1})),
            ProtocolFailure::NotAllowed { argument: "mode", .. }
        ));
        assert!(matches!(
            fails("navigate", json!({"mode": "forward", "magnitude": 1.5})),
            ProtocolFailure::NotAStepCount { mode: "forward", .. }
        ));
        assert!(matches!(
            fails("navigate", json!({"mode": "backward", "magnitude": 0})),
            ProtocolFailure::NotAStepCount { .. }
        ));
        assert!(matches!(
            fails("interact_pixel", json!({"intent": "slice", "x": 1, "y": 2})),
            ProtocolFailure::NotAllowed { argument: "intent", .. }
        ));
        assert!(matches!(
            fails("report", json!({"status": "done", "summary": "x"})),
            ProtocolFailure::NotAllowed { argument: "status", .. }
        ));
        assert!(matches!(
            fails("look", json!({"direction": "left", "magnitude": 10})),
            ProtocolFailure::NotAllowed { .. }
        ));
        // A whole number within VIGIL's tolerance is a step count; a turn takes any number.
        assert!(check("navigate", json!({"mode": "forward", "magnitude": 2.0000001})).is_ok());
        assert!(check("navigate", json!({"mode": "turn_right", "magnitude": -30})).is_ok());
    }
}

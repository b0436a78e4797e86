//! The action language: what an agent may do in a world, with one canonical text form per action.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Metres the agent moves per navigation step (AI2-THOR's grid size).
pub const MOVE_STEP_METRES: f64 = 0.25;
/// Degrees the agent turns per `turn_left` / `turn_right` step.
pub const TURN_STEP_DEGREES: f64 = 30.0;
/// Degrees the camera tilts per `look_up` / `look_down` step.
pub const TILT_STEP_DEGREES: f64 = 30.0;
/// Lowest camera tilt (looking up), degrees; positive tilt looks down, as AI2-THOR's horizon.
pub const TILT_MIN_DEGREES: f64 = -30.0;
/// Highest camera tilt (looking down), degrees.
pub const TILT_MAX_DEGREES: f64 = 60.0;
/// Upper end of the normalised image coordinates the model uses for pixels.
pub const PIXEL_COORD_MAX: f64 = 1000.0;
/// The most unit steps one `navigate` takes ([`ActionLimits`]' default, and the tool schema's bound).
pub const MAX_NAVIGATE_STEPS: u32 = 5;

/// Direction of a `navigate` action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Move along the heading.
    Forward,
    /// Move against the heading.
    Backward,
    /// Strafe left without turning.
    Left,
    /// Strafe right without turning.
    Right,
    /// Rotate counter-clockwise by 30° per step.
    TurnLeft,
    /// Rotate clockwise by 30° per step.
    TurnRight,
    /// Tilt the camera up by 30° per step.
    LookUp,
    /// Tilt the camera down by 30° per step.
    LookDown,
}

/// Verb of an `interact_pixel` action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verb {
    /// Pick up the object under the pixel.
    Pick,
    /// Place the held object in or on the object under the pixel.
    Place,
    /// Open the object under the pixel.
    Open,
    /// Close the object under the pixel.
    Close,
    /// Switch on the object under the pixel.
    Activate,
    /// Switch off the object under the pixel.
    Deactivate,
    /// Slice the object under the pixel with the knife in hand. The function-call interface's tool schema and
    /// prompt leave it out (no VIGIL task needs it); the skill interface's slice skills use it.
    Slice,
    /// Select the object under the pixel without touching it: valid when an object is there, in reach or not, and
    /// the world does not change (VIGIL's `ground` intent). The step's `target` names what was selected.
    Ground,
}

/// Status of a terminal `report`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReportStatus {
    /// The agent claims the task is done.
    Success,
    /// The agent claims the task cannot be done.
    Failure,
}

/// One action of the agent.
///
/// Pixel coordinates are image-normalised to `[0, 1000]`: `x` from the left edge, `y` from the top.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "name", rename_all = "snake_case")]
pub enum Action {
    /// Move, turn or tilt by `steps` unit steps.
    Navigate {
        /// Which way.
        direction: Direction,
        /// How many unit steps, `1..=ActionLimits::max_navigate_steps`.
        steps: u32,
    },
    /// Act on the object seen at a pixel.
    InteractPixel {
        /// What to do.
        verb: Verb,
        /// Horizontal coordinate in `[0, 1000]`.
        x: f64,
        /// Vertical coordinate in `[0, 1000]`.
        y: f64,
    },
    /// End the episode with a claim.
    Report {
        /// Success or failure.
        status: ReportStatus,
        /// A short answer, for questions about state ("yes", "no").
        #[serde(default, skip_serializing_if = "Option::is_none")]
        answer: Option<String>,
    },
    /// Run skill `id` of the episode's numbered skill list (the skill interface, EmbodiedBench-style). A backend
    /// with no skills of its own runs it through the house's skill env (praxis-house's `SkillEnv`); one that has them (an EmbodiedBench
    /// env) takes the id as it is.
    Skill {
        /// The skill's index in the list.
        id: u32,
    },
    /// Let go of what is held: it falls to the floor at the agent's feet. A skill's low-level action ("drop the
    /// object in hand"), not in the function-call language.
    Drop,
}

/// Bounds an action must respect to be well formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ActionLimits {
    /// Largest `steps` a single `navigate` may take.
    pub max_navigate_steps: u32,
}

impl Default for ActionLimits {
    fn default() -> Self {
        Self { max_navigate_steps: MAX_NAVIGATE_STEPS }
    }
}

/// Why an action is not well formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// `steps` outside `1..=max`.
    #[error("steps {steps} is out of range: use an integer from 1 to {max}")]
    StepsOutOfRange {
        /// What was given.
        steps: i64,
        /// The configured cap.
        max: u32,
    },
    /// A pixel coordinate outside `[0, 1000]` or not a finite number.
    #[error("coordinate {axis}={value} is out of range: use a number from 0 to 1000 (image-normalised)")]
    CoordinateOutOfRange {
        /// `x` or `y`.
        axis: &'static str,
        /// What was given.
        value: f64,
    },
    /// A name that is not a direction, verb or status (after synonyms).
    #[error("unknown {what} {given:?}: expected one of {expected}")]
    Unknown {
        /// `direction`, `verb` or `status`.
        what: &'static str,
        /// What was given.
        given: String,
        /// The accepted canonical names.
        expected: &'static str,
    },
}

/// Synonyms accepted for directions, verbs and statuses, mapped to their canonical names.
///
/// This is the one table of synonyms; the parser and the docs read it.
pub const SYNONYMS: &[(&str, &str)] = &[
    ("move_forward", "forward"),
    ("moveahead", "forward"),
    ("move_ahead", "forward"),
    ("ahead", "forward"),
    ("move_backward", "backward"),
    ("moveback", "backward"),
    ("move_back", "backward"),
    ("back", "backward"),
    ("move_left", "left"),
    ("moveleft", "left"),
    ("strafe_left", "left"),
    ("move_right", "right"),
    ("moveright", "right"),
    ("strafe_right", "right"),
    ("rotate_left", "turn_left"),
    ("rotateleft", "turn_left"),
    ("rotate_right", "turn_right"),
    ("rotateright", "turn_right"),
    ("lookup", "look_up"),
    ("tilt_up", "look_up"),
    ("lookdown", "look_down"),
    ("tilt_down", "look_down"),
    ("pickup", "pick"),
    ("pick_up", "pick"),
    ("grab", "pick"),
    ("take", "pick"),
    ("put", "place"),
    ("put_down", "place"),
    ("putdown", "place"),
    ("drop", "place"),
    ("toggle_on", "activate"),
    ("turn_on", "activate"),
    ("switch_on", "activate"),
    ("toggle_off", "deactivate"),
    ("turn_off", "deactivate"),
    ("switch_off", "deactivate"),
    ("cut", "slice"),
    ("succeeded", "success"),
    ("done", "success"),
    ("complete", "success"),
    ("fail", "failure"),
    ("failed", "failure"),
    ("infeasible", "failure"),
];

/// Lower-cases, trims quotes and spaces, turns spaces and dashes into `_`, then applies [`SYNONYMS`].
pub fn canonical_word(raw: &str) -> String {
    let cleaned: String = raw
        .trim()
        .trim_matches(|c: char| c == '"' || c == '\'' || c == '`')
        .trim()
        .chars()
        .map(|c| if c == ' ' || c == '-' { '_' } else { c.to_ascii_lowercase() })
        .collect();
    SYNONYMS.iter().find(|(from, _)| *from == cleaned).map(|(_, to)| (*to).to_string()).unwrap_or(cleaned)
}

impl Direction {
    /// Every direction, in canonical order.
    pub const ALL: [Direction; 8] = [
        Direction::Forward,
        Direction::Backward,
        Direction::Left,
        Direction::Right,
        Direction::TurnLeft,
        Direction::TurnRight,
        Direction::LookUp,
        Direction::LookDown,
    ];

    /// Canonical name.
    pub fn as_str(self) -> &'static str {
        crate::variant_name::variant_name(&self)
    }

    /// Parses a name or synonym.
    pub fn parse(raw: &str) -> Result<Self, ActionError> {
        let word = canonical_word(raw);
        Self::ALL.into_iter().find(|d| d.as_str() == word).ok_or(ActionError::Unknown {
            what: "direction",
            given: raw.to_string(),
            expected: "forward, backward, left, right, turn_left, turn_right, look_up, look_down",
        })
    }
}

impl Verb {
    /// Every verb, in canonical order.
    pub const ALL: [Verb; 8] =
        [Verb::Pick, Verb::Place, Verb::Open, Verb::Close, Verb::Activate, Verb::Deactivate, Verb::Slice, Verb::Ground];

    /// Canonical name.
    pub fn as_str(self) -> &'static str {
        crate::variant_name::variant_name(&self)
    }

    /// Parses a name or synonym.
    pub fn parse(raw: &str) -> Result<Self, ActionError> {
        let word = canonical_word(raw);
        Self::ALL.into_iter().find(|v| v.as_str() == word).ok_or(ActionError::Unknown {
            what: "verb",
            given: raw.to_string(),
            expected: "pick, place, open, close, activate, deactivate, slice, ground",
        })
    }
}

impl ReportStatus {
    /// Every status, in canonical order.
    pub const ALL: [ReportStatus; 2] = [ReportStatus::Success, ReportStatus::Failure];

    /// Canonical name.
    pub fn as_str(self) -> &'static str {
        crate::variant_name::variant_name(&self)
    }

    /// Parses a name or synonym.
    pub fn parse(raw: &str) -> Result<Self, ActionError> {
        match canonical_word(raw).as_str() {
            "success" => Ok(ReportStatus::Success),
            "failure" => Ok(ReportStatus::Failure),
            _ => Err(ActionError::Unknown { what: "status", given: raw.to_string(), expected: "success, failure" }),
        }
    }
}

impl Action {
    /// Checks that the action is well formed under `limits`.
    pub fn validate(&self, limits: &ActionLimits) -> Result<(), ActionError> {
        match self {
            Action::Navigate { steps, .. } => {
                if *steps == 0 || *steps > limits.max_navigate_steps {
                    return Err(ActionError::StepsOutOfRange {
                        steps: i64::from(*steps),
                        max: limits.max_navigate_steps,
                    });
                }
                Ok(())
            }
            Action::InteractPixel { x, y, .. } => {
                for (axis, value) in [("x", *x), ("y", *y)] {
                    if !value.is_finite() || !(0.0..=PIXEL_COORD_MAX).contains(&value) {
                        return Err(ActionError::CoordinateOutOfRange { axis, value });
                    }
                }
                Ok(())
            }
            Action::Report { .. } | Action::Skill { .. } | Action::Drop => Ok(()),
        }
    }

    /// Canonical function name: `navigate`, `interact_pixel`, `report`, `skill` or `drop`.
    pub fn function_name(&self) -> &'static str {
        match self {
            Action::Navigate { .. } => "navigate",
            Action::InteractPixel { .. } => "interact_pixel",
            Action::Report { .. } => "report",
            Action::Skill { .. } => "skill",
            Action::Drop => "drop",
        }
    }
}

/// Formats a coordinate without a trailing `.0` when it is whole.
fn fmt_coord(value: f64) -> String {
    if value.fract() == 0.0 && value.abs() < 1e9 { format!("{}", value as i64) } else { format!("{value}") }
}

impl fmt::Display for Action {
    /// The canonical text form used in logs and prompts: `navigate(forward, 2)`,
    /// `interact_pixel(activate, 500, 440)`, `report(success)`, `report(success, "yes")`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Action::Navigate { direction, steps } => write!(f, "navigate({}, {steps})", direction.as_str()),
            Action::InteractPixel { verb, x, y } => {
                write!(f, "interact_pixel({}, {}, {})", verb.as_str(), fmt_coord(*x), fmt_coord(*y))
            }
            Action::Report { status, answer: None } => write!(f, "report({})", status.as_str()),
            Action::Report { status, answer: Some(answer) } => {
                write!(f, "report({}, {})", status.as_str(), serde_json::Value::String(answer.clone()))
            }
            Action::Skill { id } => write!(f, "skill({id})"),
            Action::Drop => write!(f, "drop()"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_text_forms() {
        let nav = Action::Navigate { direction: Direction::Forward, steps: 2 };
        assert_eq!(nav.to_string(), "navigate(forward, 2)");
        let px = Action::InteractPixel { verb: Verb::Activate, x: 500.0, y: 440.0 };
        assert_eq!(px.to_string(), "interact_pixel(activate, 500, 440)");
        let px = Action::InteractPixel { verb: Verb::Pick, x: 12.5, y: 0.0 };
        assert_eq!(px.to_string(), "interact_pixel(pick, 12.5, 0)");
        let rep = Action::Report { status: ReportStatus::Success, answer: Some("yes".into()) };
        assert_eq!(rep.to_string(), "report(success, \"yes\")");
        assert_eq!(Action::Report { status: ReportStatus::Failure, answer: None }.to_string(), "report(failure)");
    }

    #[test]
    fn synonyms_map_to_canonical_names() {
        assert_eq!(Verb::parse("pickup"), Ok(Verb::Pick));
        assert_eq!(Verb::parse("Pick Up"), Ok(Verb::Pick));
        assert_eq!(Verb::parse("put_down"), Ok(Verb::Place));
        assert_eq!(Verb::parse("turn_on"), Ok(Verb::Activate));
        assert_eq!(Verb::parse("toggle_off"), Ok(Verb::Deactivate));
        assert_eq!(Direction::parse("move_forward"), Ok(Direction::Forward));
        assert_eq!(Direction::parse("\"turn-left\""), Ok(Direction::TurnLeft));
        assert_eq!(ReportStatus::parse("done"), Ok(ReportStatus::Success));
        assert!(Verb::parse("smash").is_err());
        // every synonym target is a canonical name of something
        for (_, to) in SYNONYMS {
            let ok = Direction::parse(to).is_ok() || Verb::parse(to).is_ok() || ReportStatus::parse(to).is_ok();
            assert!(ok, "synonym target {to} is not canonical");
        }
    }

    #[test]
    fn validation_bounds() {
        let limits = ActionLimits::default();
        assert!(Action::Navigate { direction: Direction::Left, steps: 5 }.validate(&limits).is_ok());
        assert!(Action::Navigate { direction: Direction::Left, steps: 6 }.validate(&limits).is_err());
        assert!(Action::Navigate { direction: Direction::Left, steps: 0 }.validate(&limits).is_err());
        assert!(Action::InteractPixel { verb: Verb::Open, x: 1000.0, y: 0.0 }.validate(&limits).is_ok());
        assert!(Action::InteractPixel { verb: Verb::Open, x: 1000.5, y: 0.0 }.validate(&limits).is_err());
        assert!(Action::InteractPixel { verb: Verb::Open, x: f64::NAN, y: 0.0 }.validate(&limits).is_err());
    }

    #[test]
    fn serde_round_trip() {
        let a = Action::InteractPixel { verb: Verb::Place, x: 1.0, y: 2.0 };
        let json = serde_json::to_string(&a).unwrap();
        assert_eq!(json, r#"{"name":"interact_pixel","verb":"place","x":1.0,"y":2.0}"#);
        assert_eq!(serde_json::from_str::<Action>(&json).unwrap(), a);
    }
}

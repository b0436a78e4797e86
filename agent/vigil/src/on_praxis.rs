//! VIGIL's actions on praxis's worlds, both ways: a validated [`VigilAction`] as the praxis action a backend runs
//! (with its pixel, from VIGIL's coordinates, as praxis's 0–1000 point on the same pixel), and what a praxis step
//! did as the env result VIGIL's judge reads ([`crate::EnvOutcome`]: the skill, whether the simulator did it, the
//! error in the words VIGIL's AI2-THOR env uses for the same failure).
//!
//! Where praxis's worlds differ from AI2-THOR under VIGIL's env (`vigil/envs/thor.py`):
//! - praxis's worlds turn and tilt in 30° steps: a turn or look of `d` degrees is `round(d / 30)` of them (at
//!   least one), so 45° turns 60° (half to even: 45 / 30 = 1.5 → 2) where AI2-THOR turns 45°;
//! - a move of `n` steps is `n` unit steps of 0.25 m that stop at the first block, as VIGIL's; praxis caps one
//!   navigate call at [`praxis_envs::MAX_NAVIGATE_STEPS`], so the VIGIL interface's env runs longer moves as
//!   several calls (each stopping at a block, like one).

use praxis_envs::{Action, Direction, ReportStatus as PraxisStatus, Verb, WorldState};
use serde_json::json;

use crate::actions::{Intent, LookDirection, Navigate, ReportStatus, VigilAction};
use crate::coordinates::{CoordMode, pixel};
use crate::judge::EnvOutcome;

/// Degrees of one of praxis's turn or tilt steps.
const STEP_DEGREES: f64 = praxis_envs::action::TURN_STEP_DEGREES;

/// Why a validated action cannot go to the world: VIGIL's env refuses these as protocol errors.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OffFrame {
    /// The pixel is outside the frame.
    #[error("interact_pixel point ({x}, {y}) is out of bounds for the {width}x{height} frame")]
    OutOfBounds {
        /// The pixel's column.
        x: i64,
        /// The pixel's row.
        y: i64,
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
    },
    /// A coordinate that is no number Python's `round` takes (NaN, infinite).
    #[error("interact_pixel coordinates must be finite numbers")]
    NotFinite,
}

/// Turn or tilt steps for `degrees`: the nearest whole number of praxis's steps, at least one, at most a full turn
/// (VIGIL's validation takes any number; a negative one turns the other way in AI2-THOR, and here turns one step).
fn steps_of(degrees: f64) -> u32 {
    let steps = crate::python::round_to_int(degrees.abs() / STEP_DEGREES).unwrap_or(1);
    steps.clamp(1, 12) as u32
}

/// The praxis action for `action` on a `width` × `height` frame whose points are given in `mode`.
pub fn to_praxis(action: &VigilAction, mode: CoordMode, width: u32, height: u32) -> Result<Action, OffFrame> {
    Ok(match action {
        VigilAction::Navigate(n) => match *n {
            Navigate::Forward { steps } => Action::Navigate { direction: Direction::Forward, steps },
            Navigate::Backward { steps } => Action::Navigate { direction: Direction::Backward, steps },
            Navigate::TurnLeft { degrees } => {
                Action::Navigate { direction: Direction::TurnLeft, steps: steps_of(degrees) }
            }
            Navigate::TurnRight { degrees } => {
                Action::Navigate { direction: Direction::TurnRight, steps: steps_of(degrees) }
            }
        },
        VigilAction::Look { direction, degrees } => Action::Navigate {
            direction: match direction {
                LookDirection::Up => Direction::LookUp,
                LookDirection::Down => Direction::LookDown,
            },
            steps: steps_of(*degrees),
        },
        VigilAction::InteractPixel { intent: Intent::Drop, .. } => Action::Drop,
        VigilAction::InteractPixel { intent, point } => {
            let (x, y) = point.and_then(|p| pixel(p, mode, width, height)).ok_or(OffFrame::NotFinite)?;
            if x < 0 || y < 0 || x >= i64::from(width) || y >= i64::from(height) {
                return Err(OffFrame::OutOfBounds { x, y, width, height });
            }
            // The centre of the pixel, as praxis's 0–1000 point: praxis's worlds floor it back to this pixel.
            let to_point =
                |v: i64, size: u32| (v as f64 + 0.5) / f64::from(size) * praxis_envs::action::PIXEL_COORD_MAX;
            Action::InteractPixel { verb: verb(*intent), x: to_point(x, width), y: to_point(y, height) }
        }
        VigilAction::Report { status, .. } => Action::Report {
            status: if *status == ReportStatus::Success { PraxisStatus::Success } else { PraxisStatus::Failure },
            answer: Some(status.as_str().to_string()),
        },
    })
}

fn verb(intent: Intent) -> Verb {
    match intent {
        Intent::Ground => Verb::Ground,
        Intent::OpenAccess => Verb::Open,
        Intent::CloseAccess => Verb::Close,
        Intent::Pick => Verb::Pick,
        Intent::Place => Verb::Place,
        Intent::Activate => Verb::Activate,
        Intent::Deactivate => Verb::Deactivate,
        Intent::Drop => Verb::Pick, // never reached: a drop is `Action::Drop`
    }
}

/// VIGIL's intent of a praxis verb.
fn intent_of(verb: Verb) -> &'static str {
    match verb {
        Verb::Ground => "ground",
        Verb::Open => "open_access",
        Verb::Close => "close_access",
        Verb::Pick => "pick",
        Verb::Place => "place",
        Verb::Activate => "activate",
        Verb::Deactivate => "deactivate",
        Verb::Slice => "slice",
    }
}

/// VIGIL's skill name and intent of a praxis action (`None` for an action VIGIL has no skill for).
pub fn skill_of(action: &Action) -> Option<(&'static str, Option<&'static str>)> {
    Some(match action {
        Action::Navigate { direction: Direction::LookUp | Direction::LookDown, .. } => ("look", None),
        Action::Navigate { .. } => ("navigate", None),
        Action::InteractPixel { verb, .. } => ("interact_pixel", Some(intent_of(*verb))),
        Action::Drop => ("interact_pixel", Some("drop")),
        Action::Report { .. } => ("report", None),
        Action::Skill { .. } => return None,
    })
}

/// The VIGIL call a praxis action stands for (its skill and arguments), for a trace in VIGIL's shape: moves in
/// unit steps, turns and looks in degrees, points in praxis's 0–1000 coordinates, a report with its label.
pub fn call_of(action: &Action) -> Option<(String, serde_json::Map<String, serde_json::Value>)> {
    let (skill, intent) = skill_of(action)?;
    let degrees = |steps: u32| f64::from(steps) * STEP_DEGREES;
    let args = match action {
        Action::Navigate { direction, steps } => match direction {
            Direction::Forward => json!({"mode": "forward", "magnitude": steps}),
            Direction::Backward => json!({"mode": "backward", "magnitude": steps}),
            Direction::TurnLeft => json!({"mode": "turn_left", "magnitude": degrees(*steps)}),
            Direction::TurnRight => json!({"mode": "turn_right", "magnitude": degrees(*steps)}),
            Direction::LookUp => json!({"direction": "up", "magnitude": degrees(*steps)}),
            Direction::LookDown => json!({"direction": "down", "magnitude": degrees(*steps)}),
            Direction::Left | Direction::Right => json!({"mode": direction.as_str(), "magnitude": steps}),
        },
        Action::InteractPixel { x, y, .. } => json!({"intent": intent, "x": x, "y": y}),
        Action::Drop => json!({"intent": "drop"}),
        Action::Report { status, answer } => json!({"status": report_label_of(*status, answer.as_deref())}),
        Action::Skill { .. } => return None,
    };
    Some((skill.to_string(), args.as_object().cloned().unwrap_or_default()))
}

/// [`call_of`], a click's point given as the pixel of a `width` × `height` frame it falls in (what VIGIL's trace
/// holds in its release mode; praxis's worlds floor a point to its pixel the same way).
pub fn call_in_pixels(
    action: &Action,
    width: u32,
    height: u32,
) -> Option<(String, serde_json::Map<String, serde_json::Value>)> {
    let (skill, mut args) = call_of(action)?;
    if let Action::InteractPixel { x, y, .. } = action {
        let pixel = |v: f64, size: u32| {
            let p = (v / praxis_envs::action::PIXEL_COORD_MAX * f64::from(size)).floor();
            p.clamp(0.0, f64::from(size.saturating_sub(1))) as u32
        };
        args.insert("x".into(), json!(pixel(*x, width)));
        args.insert("y".into(), json!(pixel(*y, height)));
    }
    Some((skill, args))
}

/// The report label a praxis report carries: its answer when that is one of VIGIL's labels, else `success` or
/// `fail` from its status.
pub fn report_label_of(status: PraxisStatus, answer: Option<&str>) -> &'static str {
    answer.and_then(crate::actions::report_label).unwrap_or(match status {
        PraxisStatus::Success => "success",
        PraxisStatus::Failure => "fail",
    })
}

/// A praxis world's reason for refusing an action, in the words VIGIL's AI2-THOR env reports the same failure
/// with (what [`crate::judge::failure_label`] then classifies): the phrases are praxis's house and MuJoCo worlds'
/// own. A reason not listed goes through as it is (VIGIL classifies an unknown error as an invalid action).
pub fn vigil_error(reason: &str) -> String {
    const BY_PHRASE: [(&str, &str); 12] = [
        ("out of reach", "too_far"),
        ("blocked after", "path_blocked"),
        ("hands are full", "hand_full"),
        ("is already", "already_in_target_state"),
        ("nothing to interact with at that pixel", "no clickable object has been selected"),
        ("is stuck", "interaction_no_effect"),
        ("inside something closed", "receptacle_closed"),
        ("is closed", "receptacle_closed"),
        ("cannot be picked up", "intent_not_supported"),
        ("cannot be opened or closed", "intent_not_supported"),
        ("cannot be switched on or off", "intent_not_supported"),
        ("nothing can be placed in or on", "place_not_whitelisted"),
    ];
    let lowered = reason.to_lowercase();
    BY_PHRASE
        .iter()
        .find(|(phrase, _)| lowered.contains(phrase))
        .map_or_else(|| reason.to_string(), |(_, w)| (*w).into())
}

/// What a praxis step did, as VIGIL's env result: `valid` and `reason` from the world, `report` the label of a
/// report.
pub fn env_outcome(action: &Action, valid: bool, reason: Option<&str>) -> EnvOutcome {
    let (skill, _) = skill_of(action).unwrap_or(("unsupported", None));
    let report_status = match action {
        Action::Report { status, answer } => Some(report_label_of(*status, answer.as_deref()).to_string()),
        _ => None,
    };
    EnvOutcome {
        skill: skill.to_string(),
        simulator_success: valid,
        error_message: if valid { None } else { Some(vigil_error(reason.unwrap_or("action_failed"))) },
        report_status,
        violations: Vec::new(),
    }
}

/// The category of object `id` in `world` (empty when the world has no such object).
pub fn category_in<'a>(world: &'a WorldState, id: &str) -> &'a str {
    world.objects.get(id).map_or("", |o| o.category.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn validated(skill: &str, args: serde_json::Value) -> VigilAction {
        crate::validate(skill, args.as_object().unwrap_or(&serde_json::Map::new())).unwrap_or_else(|e| panic!("{e}"))
    }

    /// `vigil/envs/thor.py` with `vigil/coordinates.py`: a pixel acts on that pixel; off the frame it is a
    /// protocol error; turns and looks become praxis's 30° steps.
    #[test]
    fn vigils_actions_become_praxis_actions_on_the_same_pixel() {
        let ground = validated("interact_pixel", json!({"intent": "locate", "x": 10, "y": 479}));
        let Ok(Action::InteractPixel { verb: Verb::Ground, x, y }) = to_praxis(&ground, CoordMode::Pixel, 640, 480)
        else {
            panic!("a ground")
        };
        assert_eq!(praxis_envs::observation::pixel_of_normalised(640, 480, x, y), (10, 479));
        let off = validated("interact_pixel", json!({"intent": "pick", "x": 640, "y": 0}));
        assert_eq!(
            to_praxis(&off, CoordMode::Pixel, 640, 480),
            Err(OffFrame::OutOfBounds { x: 640, y: 0, width: 640, height: 480 })
        );
        let turn = validated("navigate", json!({"mode": "turn_left", "magnitude": 45}));
        assert_eq!(
            to_praxis(&turn, CoordMode::Pixel, 640, 480),
            Ok(Action::Navigate { direction: Direction::TurnLeft, steps: 2 })
        );
        let drop = validated("interact_pixel", json!({"intent": "drop"}));
        assert_eq!(to_praxis(&drop, CoordMode::Pixel, 640, 480), Ok(Action::Drop));
        let report = validated("report", json!({"status": "Closed", "summary": "shut"}));
        let Ok(Action::Report { status: PraxisStatus::Failure, answer }) = to_praxis(&report, CoordMode::Pixel, 1, 1)
        else {
            panic!("a report")
        };
        assert_eq!(report_label_of(PraxisStatus::Failure, answer.as_deref()), "closed");
    }

    /// `vigil/eval/judge.py`'s failure labels of praxis's own refusals: reach, blocks, full hands and repeats are
    /// recoverable; an impossible intent is an invalid action.
    #[test]
    fn a_click_goes_back_to_the_pixel_it_came_from() {
        for (x, y) in [(0, 0), (327, 274), (639, 479)] {
            let action = to_praxis(
                &validated("interact_pixel", json!({"intent": "ground", "x": x, "y": y})),
                CoordMode::Pixel,
                640,
                480,
            )
            .unwrap();
            let (skill, args) = call_in_pixels(&action, 640, 480).unwrap();
            assert_eq!((skill.as_str(), args["x"].clone(), args["y"].clone()), ("interact_pixel", json!(x), json!(y)));
        }
    }

    #[test]
    fn praxis_refusals_get_vigils_failure_labels() {
        let label = |reason: &str| crate::judge::failure_label(Some(&vigil_error(reason)));
        assert_eq!(label("the mug is out of reach (2.1 m; reach is 1.5 m)").as_deref(), Some("too_far"));
        assert_eq!(label("blocked after 2 of 3 steps").as_deref(), Some("path_blocked"));
        assert_eq!(label("hands are full (holding mug_1)").as_deref(), Some("hand_full"));
        assert_eq!(label("the fridge is already open").as_deref(), Some("already_in_target_state"));
        assert_eq!(label("nothing to interact with at that pixel").as_deref(), Some("interaction_no_effect"));
        assert_eq!(label("the sofa cannot be picked up").as_deref(), Some("intent_not_supported"));
        assert_eq!(label("nothing in hand to place").as_deref(), Some("runtime_error"));
        let outcome = env_outcome(&Action::Drop, false, Some("nothing is held"));
        assert_eq!((outcome.skill.as_str(), outcome.simulator_success), ("interact_pixel", false));
    }
}

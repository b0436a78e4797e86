//! The hidden world state: the facts goal predicates read, as every backend reports them.

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};

/// Where the agent is: floor position in metres, heading and camera tilt in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AgentPose {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
    /// Heading, degrees counter-clockwise from east, in `[0, 360)`.
    pub yaw_deg: f64,
    /// Camera tilt, degrees; positive looks down.
    pub tilt_deg: f64,
}

/// One object's state as predicates see it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectState {
    /// Category name (`fridge`, `mug`).
    pub category: String,
    /// Centre of the object's base, metres (`x` east, `y` north, `z` up).
    pub position: [f64; 3],
    /// Switched on; `None` when the object cannot be switched.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is_on: Option<bool>,
    /// Open; `None` when the object cannot be opened.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is_open: Option<bool>,
    /// The receptacle the object is inside, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inside: Option<String>,
    /// The surface the object rests on, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub on: Option<String>,
    /// Horizontal distance from the agent to the object's footprint, metres.
    pub distance_m: f64,
    /// Some of the object is visible in the current frame.
    pub in_view: bool,
    /// A pixel (normalised `[0, 1000]`) where the object is visible, when it is; privileged, for oracles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub view_point: Option<[f64; 2]>,
    /// The object has been heated: it was inside something that heats (a microwave) while that was switched on.
    /// It stays heated (ALFRED's rule); backends without heating leave it false.
    #[serde(default, skip_serializing_if = "is_false")]
    pub heated: bool,
    /// The object has been cooled: it was inside something that cools (a fridge) while that was closed.
    #[serde(default, skip_serializing_if = "is_false")]
    pub cooled: bool,
    /// It has been sliced with a knife (sliceable items only); it stays one object, in slices.
    #[serde(default, skip_serializing_if = "is_false")]
    pub sliced: bool,
    /// It has been inside a sink while the sink's faucet was on (items only); it stays so.
    #[serde(default, skip_serializing_if = "is_false")]
    pub cleaned: bool,
}

impl ObjectState {
    /// An object of `category` at the origin, out of view, in no state: for building world states in tests and
    /// adapters, the other fields set after.
    pub fn new(category: impl Into<String>) -> Self {
        Self {
            category: category.into(),
            position: [0.0; 3],
            is_on: None,
            is_open: None,
            inside: None,
            on: None,
            distance_m: 0.0,
            in_view: false,
            view_point: None,
            heated: false,
            cooled: false,
            sliced: false,
            cleaned: false,
        }
    }
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Everything the predicates and the scorer may read.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WorldState {
    /// The agent's pose.
    pub agent: Option<AgentPose>,
    /// The object the agent holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held: Option<String>,
    /// Every object by id, sorted.
    pub objects: BTreeMap<String, ObjectState>,
    /// Ids of objects that were in view at some step of the episode so far, sorted.
    #[serde(default)]
    pub seen: BTreeSet<String>,
    /// The backend's own verdict on its task, for a backend that judges it (an EmbodiedBench env): what the
    /// [`crate::Predicate::TaskSuccess`] goal reads. `None` for backends whose goals praxis checks itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<TaskStatus>,
}

/// A backend's verdict on its own task after the last step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TaskStatus {
    /// The task's goal holds.
    pub success: bool,
    /// The fraction of the task's conditions met, 0 to 1, as the backend counts it.
    pub progress: f64,
}

//! Scene data: rooms, walls, objects and the agent's start, as plain serde data a pack can hold in full.

use serde::{Deserialize, Serialize};

use super::catalogue::{self, Category};

/// Which way an object's front (its door, its screen) faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Facing {
    /// +y.
    North,
    /// +x.
    East,
    /// -y.
    South,
    /// -x.
    West,
}

impl Facing {
    /// Unit vector of the front.
    pub fn vector(self) -> [f64; 2] {
        match self {
            Facing::North => [0.0, 1.0],
            Facing::East => [1.0, 0.0],
            Facing::South => [0.0, -1.0],
            Facing::West => [-1.0, 0.0],
        }
    }
}

/// A rectangular room.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Room {
    /// `kitchen`, `living_room`, `bedroom`.
    pub name: String,
    /// South-west corner, metres.
    pub min: [f64; 2],
    /// North-east corner, metres.
    pub max: [f64; 2],
    /// Floor colour.
    pub floor: [u8; 3],
    /// Wall colour.
    pub wall: [u8; 3],
}

/// A straight wall segment (doorways are the gaps between segments).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// One end, metres.
    pub a: [f64; 2],
    /// The other end, metres.
    pub b: [f64; 2],
    /// Colour.
    pub colour: [u8; 3],
}

/// Where an object rests.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Support {
    /// Inside a receptacle.
    Inside(String),
    /// On a surface.
    On(String),
}

/// One object of the scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneObject {
    /// Unique id: category and instance number (`mug_2`).
    pub id: String,
    /// Catalogue category.
    pub category: String,
    /// Centre of the base, metres (`x` east, `y` north, `z` up).
    pub position: [f64; 3],
    /// Extent along x, y, z, metres (already turned for `facing`).
    pub size: [f64; 3],
    /// Which way the front faces.
    pub facing: Facing,
    /// Colour name from the catalogue's palette.
    pub colour: String,
    /// Open state, for openable categories.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is_open: Option<bool>,
    /// Power state, for toggleable categories.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is_on: Option<bool>,
    /// It has been sliced (a sliceable item cut with a knife).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub sliced: bool,
    /// What it rests in or on; `None` for things on the floor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub support: Option<Support>,
    /// The room it is in.
    pub room: String,
}

impl SceneObject {
    /// The catalogue entry; scenes are validated on load, so this is always present for a loaded scene.
    pub fn category_info(&self) -> Option<&'static Category> {
        catalogue::category(&self.category)
    }

    /// Footprint as (min, max) corners.
    pub fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        let [x, y, _] = self.position;
        let [w, d, _] = self.size;
        ([x - w / 2.0, y - d / 2.0], [x + w / 2.0, y + d / 2.0])
    }

    /// The RGB colour.
    pub fn rgb(&self) -> [u8; 3] {
        catalogue::colour(&self.colour).unwrap_or([128, 128, 128])
    }
}

/// The agent's start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentStart {
    /// East, metres (a multiple of 0.25).
    pub x: f64,
    /// North, metres (a multiple of 0.25).
    pub y: f64,
    /// Heading in 30° steps counter-clockwise from east (0..12).
    pub yaw_steps: u32,
    /// Camera tilt in 30° steps, positive down (-1..=2).
    pub tilt_steps: i32,
    /// An object already in hand.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held: Option<String>,
}

/// A whole house.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Rooms, west to east.
    pub rooms: Vec<Room>,
    /// Wall segments.
    pub walls: Vec<Wall>,
    /// Objects, sorted by id.
    pub objects: Vec<SceneObject>,
    /// The agent's start.
    pub agent: AgentStart,
}

/// Why a scene cannot be loaded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SceneError {
    /// The JSON does not match the schema.
    #[error("scene does not match the house schema: {0}")]
    Schema(String),
    /// Something in the scene is inconsistent.
    #[error("scene: {0}")]
    Invalid(String),
}

impl Scene {
    /// No rooms, no walls, no objects: the scene of an episode whose backend brings its own world.
    pub fn empty() -> Self {
        Self {
            rooms: Vec::new(),
            walls: Vec::new(),
            objects: Vec::new(),
            agent: AgentStart { x: 0.0, y: 0.0, yaw_steps: 0, tilt_steps: 0, held: None },
        }
    }

    /// Whether this is [`Scene::empty`].
    pub fn is_empty(&self) -> bool {
        *self == Self::empty()
    }

    /// Parses and validates a scene.
    pub fn from_value(value: &serde_json::Value) -> Result<Self, SceneError> {
        let scene: Scene = serde::Deserialize::deserialize(value).map_err(|e| SceneError::Schema(e.to_string()))?;
        scene.validate()?;
        Ok(scene)
    }

    /// The object with this id.
    pub fn object(&self, id: &str) -> Option<&SceneObject> {
        self.objects.iter().find(|o| o.id == id)
    }

    /// The room containing a floor point.
    pub fn room_at(&self, x: f64, y: f64) -> Option<&Room> {
        self.rooms.iter().find(|r| x >= r.min[0] && x <= r.max[0] && y >= r.min[1] && y <= r.max[1])
    }

    /// Checks categories, colours, unique sorted ids, supports and states against the catalogue.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |m: String| Err(SceneError::Invalid(m));
        if self.rooms.is_empty() {
            return bad("a scene needs at least one room".into());
        }
        for pair in self.objects.windows(2) {
            if pair[0].id >= pair[1].id {
                return bad(format!("object ids must be unique and sorted: {} then {}", pair[0].id, pair[1].id));
            }
        }
        for o in &self.objects {
            let Some(cat) = o.category_info() else {
                return bad(format!("object {} has unknown category {:?}", o.id, o.category));
            };
            if catalogue::colour(&o.colour).is_none() {
                return bad(format!("object {} has unknown colour {:?}", o.id, o.colour));
            }
            if cat.openable != o.is_open.is_some() || cat.toggleable != o.is_on.is_some() {
                return bad(format!(
                    "object {}: is_open/is_on must be set exactly for openable/toggleable categories",
                    o.id
                ));
            }
            if let Some(Support::Inside(p) | Support::On(p)) = &o.support
                && self.object(p).is_none()
            {
                return bad(format!("object {} rests in/on unknown object {p}", o.id));
            }
        }
        if let Some(held) = &self.agent.held
            && !self.object(held).is_some_and(|o| o.category_info().is_some_and(|c| c.pickable))
        {
            return bad(format!("the agent starts holding {held}, which is not a pickable object of the scene"));
        }
        if self.agent.yaw_steps >= 12 || !(-1..=2).contains(&self.agent.tilt_steps) {
            return bad("agent start: yaw_steps must be 0..12 and tilt_steps -1..=2".into());
        }
        Ok(())
    }
}

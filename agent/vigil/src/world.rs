//! A praxis world state in VIGIL's shape, for [`crate::conditions`]: what VIGIL's judge reads of AI2-THOR's
//! metadata (`vigil/data/conditions.py`'s `world_state_from_metadata`), written from what a praxis backend reports
//! (`praxis_envs::WorldState`), with the episode's memory VIGIL keeps in its flags (the objects grounded, the
//! objects placed and where).
//!
//! The mapping: an object's id and category are its `objectId` and `objectType` (praxis's category names: the
//! episodes written for praxis's scenes name them); `distance` is praxis's horizontal distance to the footprint, as
//! VIGIL's 1.5 m rule reads AI2-THOR's; `visible` is "some of it in the frame" (AI2-THOR's `visible` also needs it
//! within the visibility distance, which praxis's worlds have no notion of); the receptacle or surface it is in or
//! on is its one parent; the agent's east and north are AI2-THOR's x and z.

use std::collections::BTreeMap;

use praxis_envs::WorldState;
use serde_json::{Value, json};

/// What VIGIL's judge remembers across an episode's steps (`flags.grounding_hits`, `flags.placed_objects`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Memory {
    /// Each successful `ground` on a resolved object: its id and type, in order.
    grounding_hits: Vec<(String, String)>,
    /// Each object placed, and where (never cleared).
    placed: BTreeMap<String, String>,
}

impl Memory {
    /// A successful `ground` on `id` (of `category`).
    pub fn grounded(&mut self, id: &str, category: &str) {
        self.grounding_hits.push((id.to_string(), category.to_string()));
    }

    /// A successful `place` of `object` in or on `receptacle`.
    pub fn placed(&mut self, object: &str, receptacle: &str) {
        self.placed.insert(object.to_string(), receptacle.to_string());
    }

    /// The memory as VIGIL's flags.
    pub fn flags(&self) -> Value {
        let hits: Vec<Value> =
            self.grounding_hits.iter().map(|(id, kind)| json!({"object_id": id, "object_type": kind})).collect();
        json!({"grounding_hits": hits, "placed_objects": self.placed})
    }
}

/// `world` (and `memory`) as the world state VIGIL's conditions read.
pub fn post_state(world: &WorldState, memory: &Memory) -> Value {
    let objects: Vec<Value> = world
        .objects
        .iter()
        .map(|(id, o)| {
            let parent = o.inside.as_ref().or(o.on.as_ref());
            json!({
                "objectId": id,
                "objectType": o.category,
                "distance": o.distance_m,
                "visible": o.in_view,
                "isOpen": o.is_open.unwrap_or(false),
                "openable": o.is_open.is_some(),
                "isToggled": o.is_on.unwrap_or(false),
                "toggleable": o.is_on.is_some(),
                "isPickedUp": world.held.as_deref() == Some(id.as_str()),
                "parentReceptacles": parent.map(|p| json!([p])).unwrap_or(Value::Null),
            })
        })
        .collect();
    let held_type = world.held.as_ref().and_then(|h| world.objects.get(h)).map(|o| o.category.clone());
    let agent = world
        .agent
        .map(|a| json!({"position": {"x": a.x, "z": a.y}, "rotation": {"y": a.yaw_deg}, "cameraHorizon": a.tilt_deg}));
    json!({
        "objects": objects,
        "inventory": {"held_object_id": world.held, "held_object_type": held_type},
        "flags": memory.flags(),
        "agent": agent.unwrap_or_else(|| json!({})),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conditions::evaluate;
    use praxis_envs::{AgentPose, ObjectState};

    fn object(category: &str, distance_m: f64, in_view: bool) -> ObjectState {
        ObjectState { distance_m, in_view, ..ObjectState::new(category) }
    }

    /// VIGIL's conditions judge a praxis world through this shape: near, visible, open, held, at a receptacle
    /// (by its parent or the placed-objects memory), grounded.
    #[test]
    fn vigils_conditions_read_a_praxis_world() {
        let mut world = WorldState {
            agent: Some(AgentPose { x: 1.0, y: 2.0, yaw_deg: 90.0, tilt_deg: 0.0 }),
            held: Some("mug_1".into()),
            objects: BTreeMap::new(),
            seen: Default::default(),
            task: None,
        };
        world.objects.insert("fridge_1".into(), ObjectState { is_open: Some(true), ..object("fridge", 1.2, true) });
        world
            .objects
            .insert("apple_1".into(), ObjectState { inside: Some("fridge_1".into()), ..object("apple", 1.4, false) });
        world.objects.insert("mug_1".into(), object("mug", 0.0, true));
        let mut memory = Memory::default();
        memory.grounded("fridge_1", "fridge");
        memory.placed("mug_1", "sink_1");
        let state = post_state(&world, &memory);
        let holds = |spec: Value| evaluate(&state, &spec).success;
        assert!(holds(json!({"type": "agent_near_target", "target_object_type": "fridge"})));
        assert!(holds(
            json!({"type": "object_state", "target_object_id": "fridge_1", "field": "is_open", "value": true})
        ));
        assert!(!holds(
            json!({"type": "object_state", "target_object_type": "apple", "field": "visible", "value": true})
        ));
        assert!(holds(json!({"type": "object_held", "target_object_type": "mug"})));
        assert!(holds(
            json!({"type": "object_at_receptacle", "target_object_type": "apple", "receptacle_type": "fridge"})
        ));
        assert!(holds(
            json!({"type": "object_at_receptacle", "target_object_id": "mug_1", "receptacle_object_id": "sink_1"})
        ));
        assert!(holds(json!({"type": "target_grounded", "target_object_type": "fridge"})));
        let region = json!({"min_x": 0, "max_x": 2, "min_z": 1.5, "max_z": 2.5});
        assert!(holds(json!({"type": "agent_in_region", "region": region})), "north is AI2-THOR's z");
    }
}

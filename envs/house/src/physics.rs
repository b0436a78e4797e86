//! The rules of the house: where the agent may stand, what an interaction needs, where placed things go.

use super::catalogue::{Kind, category};
use super::geometry::{point_box_distance, point_segment_distance, segments_cross, snap};
use super::scene::{Scene, SceneObject, Support};
use praxis_envs::action::Verb;

/// The agent's body radius, metres.
pub const AGENT_RADIUS_M: f64 = 0.18;
/// Half the thickness of walls, metres.
pub const WALL_HALF_THICKNESS_M: f64 = 0.05;
/// Camera height above the floor, metres.
pub const CAMERA_HEIGHT_M: f64 = 1.5;
/// How far the agent can reach: horizontal distance to the object's footprint, metres.
pub const INTERACTION_RANGE_M: f64 = 1.5;

/// Whether the agent's body fits at `(x, y)`: inside a room, clear of walls and floor-standing fixtures.
pub fn is_free(scene: &Scene, x: f64, y: f64) -> bool {
    if scene.room_at(x, y).is_none() {
        return false;
    }
    let p = [x, y];
    if scene.walls.iter().any(|w| point_segment_distance(p, w.a, w.b) < AGENT_RADIUS_M + WALL_HALF_THICKNESS_M) {
        return false;
    }
    !scene.objects.iter().any(|o| {
        blocks_floor(o) && {
            let (min, max) = o.footprint();
            point_box_distance(p, min, max) < AGENT_RADIUS_M
        }
    })
}

/// Fixtures standing on the floor block the agent; items and things on counters do not.
pub fn blocks_floor(o: &SceneObject) -> bool {
    o.support.is_none() && o.category_info().is_some_and(|c| c.kind == Kind::Fixture)
}

/// Whether a straight line on the floor from `a` to `b` crosses a wall.
pub fn wall_between(scene: &Scene, a: [f64; 2], b: [f64; 2]) -> bool {
    scene.walls.iter().any(|w| segments_cross(a, b, w.a, w.b))
}

/// Horizontal distance from a floor point to an object's footprint.
pub fn distance_to(o: &SceneObject, p: [f64; 2]) -> f64 {
    let (min, max) = o.footprint();
    point_box_distance(p, min, max)
}

/// Whether an object is hidden in a closed receptacle (directly or through its parents).
pub fn enclosed(scene: &Scene, o: &SceneObject) -> bool {
    let mut current = o;
    for _ in 0..8 {
        match &current.support {
            Some(Support::Inside(p)) | Some(Support::On(p)) => {
                let Some(parent) = scene.object(p) else { return false };
                if matches!(current.support, Some(Support::Inside(_))) && parent.is_open == Some(false) {
                    return true;
                }
                current = parent;
            }
            None => return false,
        }
    }
    false
}

/// Where an item goes when placed in or on `target`: the first free slot along the target's longer side, or
/// `None` when every slot is taken.
pub fn placement(scene: &Scene, item: &SceneObject, target: &SceneObject, inside: bool) -> Option<[f64; 3]> {
    let cat = target.category_info()?;
    let [tx, ty, tz] = target.position;
    let [w, d, h] = target.size;
    let z = if inside { tz + h * cat.inner_floor } else { tz + h * cat.top };
    let along_x = w >= d;
    let length = if along_x { w } else { d };
    let usable = (length - item.size[0].max(item.size[1])).max(0.0);
    let occupants: Vec<&SceneObject> = scene
        .objects
        .iter()
        .filter(|o| {
            o.id != item.id && matches!(&o.support, Some(Support::Inside(p) | Support::On(p)) if *p == target.id)
        })
        .collect();
    for frac in [0.5, 0.25, 0.75, 0.125, 0.875, 0.375, 0.625] {
        let offset = (frac - 0.5) * usable;
        let (x, y) = if along_x { (tx + offset, ty) } else { (tx, ty + offset) };
        let clear = occupants.iter().all(|o| {
            let gap = (o.size[0].max(o.size[1]) + item.size[0].max(item.size[1])) / 2.0;
            (o.position[0] - x).abs().max((o.position[1] - y).abs()) >= gap * 0.9
        });
        if clear {
            return Some([snap(x), snap(y), snap(z)]);
        }
    }
    None
}

/// Why `verb` cannot be applied, or `None` when it can. `held` is what the agent holds.
pub fn interaction_blocker(scene: &Scene, verb: Verb, target: &SceneObject, held: Option<&str>) -> Option<String> {
    let cat = category(&target.category)?;
    let name = &target.category;
    match verb {
        Verb::Ground => None,
        Verb::Pick => {
            if let Some(h) = held {
                Some(format!("hands are full (holding {h})"))
            } else if !cat.pickable {
                Some(format!("the {name} cannot be picked up"))
            } else if enclosed(scene, target) {
                Some(format!("the {name} is inside something closed"))
            } else {
                None
            }
        }
        Verb::Place => {
            if held.is_none() {
                Some("nothing in hand to place".into())
            } else if cat.receptacle && target.is_open == Some(false) {
                Some(format!("the {name} is closed"))
            } else if !cat.receptacle && !cat.surface {
                Some(format!("nothing can be placed in or on the {name}"))
            } else {
                None
            }
        }
        Verb::Open | Verb::Close => {
            let want_open = verb == Verb::Open;
            match target.is_open {
                None => Some(format!("the {name} cannot be opened or closed")),
                Some(open) if open == want_open => {
                    Some(format!("the {name} is already {}", if open { "open" } else { "closed" }))
                }
                Some(_) => None,
            }
        }
        Verb::Slice => {
            if !cat.sliceable {
                Some(format!("the {name} cannot be sliced"))
            } else if target.sliced {
                Some(format!("the {name} is already sliced"))
            } else if held.is_none_or(|h| scene.object(h).is_none_or(|o| o.category != "knife")) {
                Some("slicing needs a knife in hand".into())
            } else if enclosed(scene, target) {
                Some(format!("the {name} is inside something closed"))
            } else {
                None
            }
        }
        Verb::Activate | Verb::Deactivate => {
            let want_on = verb == Verb::Activate;
            match target.is_on {
                None => Some(format!("the {name} cannot be switched on or off")),
                Some(on) if on == want_on => Some(format!("the {name} is already {}", if on { "on" } else { "off" })),
                Some(_) => None,
            }
        }
    }
}

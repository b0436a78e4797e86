//! The rearrangement skills (EB-Habitat's, on house scenes): receptacle-centred, with preconditions by distance.
//!
//! The list ([`rearrange_skills`]) names every receptacle and surface fixture of the scene by a label ("the
//! counter 2 in the kitchen": the category, its number when the house has several, its room): navigate to each,
//! pick up each pickable category, place at each, open and close each that opens. A pack keeps one house layout
//! for all its episodes (only the items change), so the list is the same in every episode, as EB-Habitat's is.
//!
//! The rules, after EB-Habitat's:
//! - **navigate to** walks to face the receptacle (it fails only when the receptacle cannot be reached);
//! - **pick up** takes the nearest item of the category within 1.5 m of the robot, with empty hands; an item
//!   inside a closed receptacle cannot be picked;
//! - **place at** needs an item in hand and the robot within 2.0 m of the receptacle, which must not be closed;
//! - **open** and **close** need the robot within 2.0 m and the other state.
//!
//! A failed precondition changes nothing and says why. The actions themselves are the backend's low-level ones
//! (a step or two to face what is acted on, then a click at its pixel), so the skills run on MuJoCo as on the
//! built-in world; [`crate::skill_exec`] runs them, as it runs EB-ALFRED's. This module holds the list, the
//! ranges and the rearrangement oracle.

use praxis_envs::predicate::Predicate;
use praxis_envs::world_state::WorldState;

use super::catalogue::{CATALOGUE, Kind, category};
use super::oracle::sync_scene;
use super::scene::Scene;
use super::skill::Skill;

/// The farthest an item may be for pick up, metres (EB-Habitat's).
pub const PICK_RANGE_M: f64 = 1.5;
/// The farthest a receptacle may be for place, open and close, metres (EB-Habitat's).
pub const PLACE_RANGE_M: f64 = 2.0;
/// The footprint navigation aims at: a receptacle's middle.
pub(crate) const CENTRE_SIZE_M: f64 = 0.3;

/// The receptacles and surfaces a rearrangement list names, in id order: fixtures only (a bowl or a plate moves).
pub fn receptacles(scene: &Scene) -> Vec<&super::scene::SceneObject> {
    let mut out: Vec<_> = scene
        .objects
        .iter()
        .filter(|o| category(&o.category).is_some_and(|c| c.kind == Kind::Fixture && (c.receptacle || c.surface)))
        .collect();
    out.sort_by(|a, b| a.id.cmp(&b.id));
    out
}

/// A receptacle's name in the list: "fridge in the kitchen", or "counter 2 in the kitchen" when the house has
/// several counters (numbered in id order).
pub fn receptacle_label(scene: &Scene, id: &str) -> String {
    let Some(o) = scene.object(id) else { return id.to_string() };
    let mut same: Vec<&str> =
        scene.objects.iter().filter(|x| x.category == o.category).map(|x| x.id.as_str()).collect();
    same.sort_unstable();
    let plain = o.category.replace('_', " ");
    let name = match same.iter().position(|x| *x == id) {
        Some(k) if same.len() > 1 => format!("{plain} {}", k + 1),
        _ => plain,
    };
    format!("{name} in the {}", o.room.replace('_', " "))
}

/// The list: navigate to each receptacle, pick up each pickable category, place at each receptacle, open and
/// close each that opens.
pub fn rearrange_skills(scene: &Scene) -> Vec<Skill> {
    let named: Vec<(String, String, bool)> = receptacles(scene)
        .iter()
        .map(|o| (o.id.clone(), receptacle_label(scene, &o.id), category(&o.category).is_some_and(|c| c.openable)))
        .collect();
    let mut out: Vec<Skill> =
        named.iter().map(|(id, label, _)| Skill::NavigateTo { id: id.clone(), label: label.clone() }).collect();
    out.extend(CATALOGUE.iter().filter(|c| c.pickable).map(|c| Skill::PickUp(c.name.to_string())));
    out.extend(named.iter().map(|(id, label, _)| Skill::PlaceAt { id: id.clone(), label: label.clone() }));
    for (id, label, _) in named.iter().filter(|(_, _, openable)| *openable) {
        out.push(Skill::OpenAt { id: id.clone(), label: label.clone() });
        out.push(Skill::CloseAt { id: id.clone(), label: label.clone() });
    }
    out
}

/// The rearrangement oracle: for the first unmet part of the goal (an `any` takes its first part), navigate to
/// where the item is, open what encloses it, pick it up, navigate to the destination, open it if closed, place.
pub struct RearrangeOracle {
    scene: Scene,
    goal: Predicate,
}

impl RearrangeOracle {
    /// An oracle for an episode with this scene and goal.
    pub fn new(scene: Scene, goal: Predicate) -> Self {
        Self { scene, goal }
    }

    /// The next plan (empty when the goal holds or no plan is known).
    pub fn next_plan(&mut self, world: &WorldState) -> Vec<Skill> {
        sync_scene(&mut self.scene, world);
        let part = match self.goal.first_unmet(world) {
            Some(Predicate::Any(options)) => options.first(),
            other => other,
        };
        part.map(|p| self.plan_for(p, world)).unwrap_or_default()
    }

    fn plan_for(&self, part: &Predicate, world: &WorldState) -> Vec<Skill> {
        let (Predicate::Inside { object, receptacle: dest } | Predicate::On { object, surface: dest }) = part else {
            return Vec::new();
        };
        let mut plan = Vec::new();
        if world.held.as_deref() != Some(object.as_str()) {
            let Some(state) = world.objects.get(object) else { return Vec::new() };
            let Some(source) = state.inside.clone().or_else(|| state.on.clone()) else { return Vec::new() };
            plan.push(self.navigate(&source));
            if world.objects.get(&source).is_some_and(|s| s.is_open == Some(false)) {
                plan.push(self.at(&source, true));
            }
            plan.push(Skill::PickUp(state.category.clone()));
        }
        plan.push(self.navigate(dest));
        if world.objects.get(dest).is_some_and(|d| d.is_open == Some(false)) {
            plan.push(self.at(dest, true));
        }
        plan.push(Skill::PlaceAt { id: dest.clone(), label: receptacle_label(&self.scene, dest) });
        plan
    }

    fn navigate(&self, id: &str) -> Skill {
        Skill::NavigateTo { id: id.to_string(), label: receptacle_label(&self.scene, id) }
    }

    fn at(&self, id: &str, open: bool) -> Skill {
        let label = receptacle_label(&self.scene, id);
        if open { Skill::OpenAt { id: id.to_string(), label } } else { Skill::CloseAt { id: id.to_string(), label } }
    }
}

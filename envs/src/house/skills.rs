//! The numbered skill list of the skill interface (EmbodiedBench's high-level suites), for house scenes.
//!
//! The list has a fixed part, the same for every episode and in a fixed order (find each category, pick up each
//! pickable category, put down and drop what is held, open and close each openable category, turn each
//! switchable category on and off, slice each sliceable category), then a scene part for categories the scene holds several of: "find a
//! cabinet_1", "find a cabinet_2", ... for each instance in id order, with open and close for openable ones. The
//! bare "find a cabinet" goes to the nearest instance it can reach, as EmbodiedBench's does; EmbodiedBench leaves
//! its first instance without a numbered skill, which makes that instance unreachable by name whenever another is
//! nearer, so here every instance has one. A skill's id is its position in the list, so the fixed part's ids never
//! change between episodes.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::catalogue::CATALOGUE;
use super::scene::Scene;

/// Which skills an episode's list holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SkillSet {
    /// EB-ALFRED's: find, pick up, put down, open/close, turn on/off, slice ([`skills_for_scene`]).
    #[default]
    Alfred,
    /// EB-Habitat's receptacle-centred rearrangement skills: navigate to, pick up, place at, open/close
    /// ([`super::rearrange::rearrange_skills`]).
    Rearrange,
}

impl SkillSet {
    /// Whether this is the default (packs without the field stay as they were).
    pub fn is_alfred(&self) -> bool {
        *self == SkillSet::Alfred
    }
}

/// One skill: what the model picks by number.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Skill {
    /// Go next to an instance of a category and face it: the nearest reachable one (`instance: None`), or the
    /// `instance`-th in id order (from 1).
    Find {
        /// The category.
        category: String,
        /// The instance, from 1.
        instance: Option<usize>,
    },
    /// Pick up the nearest visible instance of a category.
    PickUp(String),
    /// Put what is held into (or onto) the receptacle last found.
    PutDown,
    /// Drop what is held where the agent stands.
    Drop,
    /// Open an instance of a category (as [`Skill::Find`] names instances).
    Open {
        /// The category.
        category: String,
        /// The instance, from 1.
        instance: Option<usize>,
    },
    /// Close it.
    Close {
        /// The category.
        category: String,
        /// The instance, from 1.
        instance: Option<usize>,
    },
    /// Switch a category's nearest instance on.
    TurnOn(String),
    /// Switch it off.
    TurnOff(String),
    /// Slice the nearest visible instance of a category with the knife in hand.
    Slice(String),
    /// Rearrangement: go to a receptacle (named by its label, "the counter 2 in the kitchen").
    NavigateTo {
        /// The receptacle's id.
        id: String,
        /// Its name in the list.
        label: String,
    },
    /// Rearrangement: put what is held at a receptacle within reach.
    PlaceAt {
        /// The receptacle's id.
        id: String,
        /// Its name in the list.
        label: String,
    },
    /// Rearrangement: open a receptacle the robot is at.
    OpenAt {
        /// The receptacle's id.
        id: String,
        /// Its name in the list.
        label: String,
    },
    /// Rearrangement: close it.
    CloseAt {
        /// The receptacle's id.
        id: String,
        /// Its name in the list.
        label: String,
    },
}

impl std::fmt::Display for Skill {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let named = |category: &str, instance: &Option<usize>| match instance {
            Some(k) => format!("{category}_{k}"),
            None => category.to_string(),
        };
        match self {
            Self::Find { category, instance } => write!(f, "find a {}", named(category, instance)),
            Self::PickUp(c) => write!(f, "pick up the {c}"),
            Self::PutDown => write!(f, "put down the object in hand"),
            Self::Drop => write!(f, "drop the object in hand"),
            Self::Open { category, instance } => write!(f, "open the {}", named(category, instance)),
            Self::Close { category, instance } => write!(f, "close the {}", named(category, instance)),
            Self::TurnOn(c) => write!(f, "turn on the {c}"),
            Self::TurnOff(c) => write!(f, "turn off the {c}"),
            Self::Slice(c) => write!(f, "slice the {c}"),
            Self::NavigateTo { label, .. } => write!(f, "navigate to the {label}"),
            Self::PlaceAt { label, .. } => write!(f, "place at the {label}"),
            Self::OpenAt { label, .. } => write!(f, "open the {label}"),
            Self::CloseAt { label, .. } => write!(f, "close the {label}"),
        }
    }
}

/// The fixed part of the list: the same skills with the same ids in every episode.
pub fn fixed_skills() -> Vec<Skill> {
    let mut out: Vec<Skill> =
        CATALOGUE.iter().map(|c| Skill::Find { category: c.name.to_string(), instance: None }).collect();
    out.extend(CATALOGUE.iter().filter(|c| c.pickable).map(|c| Skill::PickUp(c.name.to_string())));
    out.push(Skill::PutDown);
    out.push(Skill::Drop);
    for c in CATALOGUE.iter().filter(|c| c.openable) {
        out.push(Skill::Open { category: c.name.to_string(), instance: None });
        out.push(Skill::Close { category: c.name.to_string(), instance: None });
    }
    for c in CATALOGUE.iter().filter(|c| c.toggleable) {
        out.push(Skill::TurnOn(c.name.to_string()));
        out.push(Skill::TurnOff(c.name.to_string()));
    }
    out.extend(CATALOGUE.iter().filter(|c| c.sliceable).map(|c| Skill::Slice(c.name.to_string())));
    out
}

/// The episode's list: the fixed part, then the scene's extra instances (categories in name order, instances in
/// id order).
pub fn skills_for_scene(scene: &Scene) -> Vec<Skill> {
    let mut out = fixed_skills();
    let mut by_category: BTreeMap<&str, usize> = BTreeMap::new();
    for o in &scene.objects {
        *by_category.entry(o.category.as_str()).or_default() += 1;
    }
    for (category, count) in by_category {
        let openable = CATALOGUE.iter().any(|c| c.name == category && c.openable);
        for k in (1..=count).filter(|_| count > 1) {
            out.push(Skill::Find { category: category.to_string(), instance: Some(k) });
            if openable {
                out.push(Skill::Open { category: category.to_string(), instance: Some(k) });
                out.push(Skill::Close { category: category.to_string(), instance: Some(k) });
            }
        }
    }
    out
}

/// The episode's list of `set` for `scene`.
pub fn skills_of(scene: &Scene, set: SkillSet) -> Vec<Skill> {
    match set {
        SkillSet::Alfred => skills_for_scene(scene),
        SkillSet::Rearrange => super::rearrange::rearrange_skills(scene),
    }
}

/// The episode's list as the model is shown it: each skill's name, indexed by id.
pub fn skill_names(scene: &Scene, set: SkillSet) -> Vec<String> {
    skills_of(scene, set).iter().map(Skill::to_string).collect()
}

/// The id of `skill` in a list of names (`None` when the list has no such skill).
pub fn skill_id(names: &[String], skill: &Skill) -> Option<u32> {
    let name = skill.to_string();
    names.iter().position(|n| *n == name).map(|i| i as u32)
}

/// The object a skill's instance names: the `instance`-th object of the category in id order (`None` and 1: the
/// first), or `None` when the scene has no such instance.
pub fn instance_id<'a>(scene: &'a Scene, category: &str, instance: Option<usize>) -> Option<&'a str> {
    let mut ids: Vec<&str> = scene.objects.iter().filter(|o| o.category == category).map(|o| o.id.as_str()).collect();
    ids.sort_unstable();
    ids.get(instance.unwrap_or(1).checked_sub(1)?).copied()
}

/// The skill name's parts for exactly the object `id`: its category, and its instance number when the scene has
/// several of the category (the inverse of [`instance_id`]); `None` for an id the scene does not have.
pub fn instance_of(scene: &Scene, id: &str) -> Option<(String, Option<usize>)> {
    let category = &scene.object(id)?.category;
    let mut ids: Vec<&str> = scene.objects.iter().filter(|o| &o.category == category).map(|o| o.id.as_str()).collect();
    ids.sort_unstable();
    let k = ids.iter().position(|i| *i == id)? + 1;
    Some((category.clone(), (ids.len() > 1).then_some(k)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_with(objects: &[(&str, &str)]) -> Scene {
        let mut scene: Scene = serde_json::from_value(serde_json::json!({
            "rooms": [{"name": "kitchen", "min": [0.0, 0.0], "max": [4.0, 4.0], "floor": [1, 1, 1], "wall": [2, 2, 2]}],
            "walls": [], "objects": [], "agent": {"x": 1.0, "y": 1.0, "yaw_steps": 0, "tilt_steps": 0}
        }))
        .unwrap();
        for (id, category) in objects {
            scene.objects.push(
                serde_json::from_value(serde_json::json!({
                    "id": id, "category": category, "position": [1.0, 1.0, 0.0], "size": [0.5, 0.5, 0.5],
                    "facing": "south", "colour": "red", "room": "kitchen"
                }))
                .unwrap(),
            );
        }
        scene
    }

    #[test]
    fn the_fixed_part_is_the_catalogue_in_a_fixed_order() {
        let fixed = fixed_skills();
        let names: Vec<String> = fixed.iter().map(Skill::to_string).collect();
        assert_eq!(names[0], "find a apple");
        assert_eq!(names.iter().filter(|n| n.starts_with("find a ")).count(), CATALOGUE.len());
        let put = names.iter().position(|n| n == "put down the object in hand").unwrap();
        assert_eq!(names[put + 1], "drop the object in hand");
        assert!(names[..put].iter().any(|n| n == "pick up the mug") && !names.iter().any(|n| n == "pick up the sofa"));
        assert!(names.iter().any(|n| n == "open the fridge") && names.iter().any(|n| n == "turn off the lamp"));
        let unique: std::collections::BTreeSet<&String> = names.iter().collect();
        assert_eq!(unique.len(), names.len(), "every name is one skill");
    }

    #[test]
    fn a_scene_adds_its_extra_instances_after_the_fixed_part() {
        let scene =
            scene_with(&[("cabinet_2", "cabinet"), ("cabinet_1", "cabinet"), ("mug_1", "mug"), ("mug_7", "mug")]);
        let all = skill_names(&scene, SkillSet::Alfred);
        let fixed = fixed_skills().len();
        assert_eq!(
            all[fixed..],
            [
                "find a cabinet_1",
                "open the cabinet_1",
                "close the cabinet_1",
                "find a cabinet_2",
                "open the cabinet_2",
                "close the cabinet_2",
                "find a mug_1",
                "find a mug_2"
            ]
            .map(String::from)
        );
        assert_eq!(instance_id(&scene, "cabinet", None), Some("cabinet_1"));
        assert_eq!(instance_id(&scene, "mug", Some(2)), Some("mug_7"), "instances count in id order");
        assert_eq!(instance_id(&scene, "mug", Some(3)), None);
        assert_eq!(instance_id(&scene, "sofa", None), None);
        assert_eq!(instance_of(&scene, "mug_7"), Some(("mug".to_string(), Some(2))));
        assert_eq!(instance_of(&scene, "cabinet_1"), Some(("cabinet".to_string(), Some(1))));
        assert_eq!(instance_of(&scene, "sofa_1"), None);
    }
}

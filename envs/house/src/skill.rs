//! One skill of the skill interface ([`Skill`]), the skill sets ([`SkillSet`]), and how a skill names a scene's
//! objects: by category, with an instance number when the scene has several ([`instance_id`], [`instance_of`]).
//! The lists themselves are [`crate::skills`]'.

use serde::{Deserialize, Serialize};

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

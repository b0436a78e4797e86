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

use super::catalogue::CATALOGUE;
use super::scene::Scene;
pub use super::skill::{Skill, SkillSet, instance_id, instance_of, skill_id};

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

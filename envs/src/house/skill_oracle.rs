//! The skill oracle: a privileged planner for the skill interface. Each turn it reads the world state, takes the
//! first unmet part of the goal, and answers with the few skills that meet it, as a model answers with a plan;
//! after the plan runs it is asked again. It names instances exactly ("find a cabinet_2"), so its plans never
//! depend on which instance is nearest.

use crate::predicate::Predicate;
use crate::world_state::WorldState;

use super::catalogue::{Kind, category};
use super::physics::{distance_to, placement};
use super::scene::{Scene, Support};
use super::skills::Skill;

/// The planner for one episode.
pub struct SkillOracle {
    scene: Scene,
    goal: Predicate,
}

impl SkillOracle {
    /// An oracle for an episode with this scene and goal.
    pub fn new(scene: Scene, goal: Predicate) -> Self {
        Self { scene, goal }
    }

    /// The next plan: the skills for the first unmet part of the goal, or an empty plan when the goal holds (or
    /// no plan is known for it).
    pub fn next_plan(&mut self, world: &WorldState) -> Vec<Skill> {
        self.sync(world);
        let parts: Vec<Predicate> = match &self.goal {
            Predicate::All(parts) => parts.clone(),
            other => vec![other.clone()],
        };
        for part in &parts {
            if part.eval(world).unwrap_or(true) {
                continue;
            }
            return self.plan_for(part, world);
        }
        Vec::new()
    }

    fn plan_for(&self, part: &Predicate, world: &WorldState) -> Vec<Skill> {
        let find = |id: &str| self.find(world, id);
        let cat = |id: &str| world.objects.get(id).map(|o| o.category.clone()).unwrap_or_default();
        match part {
            Predicate::IsOn(x) => vec![find(x), Skill::TurnOn(cat(x))],
            Predicate::IsOpen(x) => vec![find(x), self.open(world, x, true)],
            Predicate::Not(inner) => match inner.as_ref() {
                Predicate::IsOn(x) => vec![find(x), Skill::TurnOff(cat(x))],
                Predicate::IsOpen(x) => vec![find(x), self.open(world, x, false)],
                _ => Vec::new(),
            },
            Predicate::Near { object, .. } | Predicate::InView(object) | Predicate::Seen(object) => vec![find(object)],
            Predicate::Holding(x) => self.fetch(world, x),
            Predicate::Inside { object, receptacle: dest } | Predicate::On { object, surface: dest } => {
                if world.held.as_deref() != Some(object.as_str()) {
                    return self.fetch(world, object);
                }
                self.put_into(world, dest)
            }
            Predicate::IsHeated(x) | Predicate::IsCooled(x) => {
                let heat = matches!(part, Predicate::IsHeated(_));
                let does = |id: &str| {
                    world
                        .objects
                        .get(id)
                        .and_then(|o| category(&o.category))
                        .is_some_and(|c| if heat { c.heats } else { c.cools })
                };
                let finish = |a: &str| if heat { Skill::TurnOn(cat(a)) } else { self.open(world, a, false) };
                if let Some(a) = world.objects.get(x).and_then(|o| o.inside.clone()).filter(|a| does(a)) {
                    return vec![find(&a), finish(&a)];
                }
                if world.held.as_deref() != Some(x.as_str()) {
                    return self.fetch(world, x);
                }
                let mut appliances: Vec<(&String, f64)> =
                    world.objects.iter().filter(|(id, _)| does(id)).map(|(id, o)| (id, o.distance_m)).collect();
                appliances.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(b.0)));
                let Some((a, _)) = appliances.first() else { return Vec::new() };
                let mut plan = self.put_into(world, a);
                plan.push(finish(a));
                plan
            }
            Predicate::All(_) | Predicate::Any(_) => Vec::new(),
        }
    }

    /// Into the hand: put away what is held, open what encloses `x`, find it, pick it up.
    fn fetch(&self, world: &WorldState, x: &str) -> Vec<Skill> {
        let mut plan = Vec::new();
        if let Some(held) = world.held.as_deref()
            && held != x
        {
            match self.put_away_spot(world, held) {
                Some(spot) => {
                    plan.push(self.find(world, &spot));
                    plan.push(Skill::PutDown);
                }
                None => return Vec::new(),
            }
        }
        if let Some(r) = world.objects.get(x).and_then(|o| o.inside.clone())
            && world.objects.get(&r).is_some_and(|o| o.is_open == Some(false))
        {
            plan.push(self.find(world, &r));
            plan.push(self.open(world, &r, true));
        }
        plan.push(self.find(world, x));
        plan.push(Skill::PickUp(world.objects.get(x).map(|o| o.category.clone()).unwrap_or_default()));
        plan
    }

    /// What is held into or onto `dest`: find it, open it if closed, put down.
    fn put_into(&self, world: &WorldState, dest: &str) -> Vec<Skill> {
        let mut plan = vec![self.find(world, dest)];
        if world.objects.get(dest).is_some_and(|o| o.is_open == Some(false)) {
            plan.push(self.open(world, dest, true));
        }
        plan.push(Skill::PutDown);
        plan
    }

    /// "find" for exactly `id`: numbered when the scene has several of its category.
    fn find(&self, world: &WorldState, id: &str) -> Skill {
        let (category, instance) = self.instance(world, id);
        Skill::Find { category, instance }
    }

    fn open(&self, world: &WorldState, id: &str, open: bool) -> Skill {
        let (category, instance) = self.instance(world, id);
        if open { Skill::Open { category, instance } } else { Skill::Close { category, instance } }
    }

    fn instance(&self, world: &WorldState, id: &str) -> (String, Option<usize>) {
        let category = world.objects.get(id).map(|o| o.category.clone()).unwrap_or_default();
        let mut ids: Vec<&String> =
            world.objects.iter().filter(|(_, o)| o.category == category).map(|(i, _)| i).collect();
        ids.sort();
        let k = ids.iter().position(|i| i.as_str() == id).map_or(1, |p| p + 1);
        (category, (ids.len() > 1).then_some(k))
    }

    /// The nearest fixture surface with room for the held item.
    fn put_away_spot(&self, world: &WorldState, held: &str) -> Option<String> {
        let item = self.scene.object(held)?;
        let here = world.agent.map(|a| [a.x, a.y])?;
        let mut options: Vec<(f64, &str)> = self
            .scene
            .objects
            .iter()
            .filter(|o| o.id != held && category(&o.category).is_some_and(|c| c.surface && c.kind == Kind::Fixture))
            .filter(|o| placement(&self.scene, item, o, false).is_some())
            .map(|o| (distance_to(o, here), o.id.as_str()))
            .collect();
        options.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(b.1)));
        options.first().map(|(_, id)| (*id).to_string())
    }

    /// Items' places from the world state (the scene's are where they started).
    fn sync(&mut self, world: &WorldState) {
        for o in &mut self.scene.objects {
            if let Some(s) = world.objects.get(&o.id) {
                o.position = s.position;
                o.is_open = s.is_open;
                o.is_on = s.is_on;
                o.support = match (&s.inside, &s.on) {
                    (Some(p), _) => Some(Support::Inside(p.clone())),
                    (None, Some(p)) => Some(Support::On(p.clone())),
                    _ => None,
                };
            }
        }
    }
}

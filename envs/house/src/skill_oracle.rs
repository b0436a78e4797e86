//! The skill oracle: a privileged planner for the skill interface. Each turn it reads the world state, takes the
//! first unmet part of the goal, and answers with the few skills that meet it, as a model answers with a plan;
//! after the plan runs it is asked again. It names instances exactly ("find a cabinet_2"), so its plans never
//! depend on which instance is nearest.

use praxis_envs::predicate::Predicate;
use praxis_envs::world_state::WorldState;

use super::oracle::{held_knife, nearest_appliance, nearest_of, put_away_spot, sync_scene, treats};
use super::rearrange::RearrangeOracle;
use super::scene::Scene;
use super::skills::{Skill, SkillSet, instance_of};

/// The planner for one episode.
pub struct SkillOracle {
    scene: Scene,
    goal: Predicate,
    /// The rearrangement skills' planner, for an episode of that set.
    rearrange: Option<Box<RearrangeOracle>>,
}

impl SkillOracle {
    /// An oracle for an episode with this scene and goal, planning with the skills of `set`.
    pub fn new(scene: Scene, goal: Predicate, set: SkillSet) -> Self {
        let rearrange =
            (set == SkillSet::Rearrange).then(|| Box::new(RearrangeOracle::new(scene.clone(), goal.clone())));
        Self { scene, goal, rearrange }
    }

    /// The next plan: the skills for the first unmet part of the goal, or an empty plan when the goal holds (or
    /// no plan is known for it).
    pub fn next_plan(&mut self, world: &WorldState) -> Vec<Skill> {
        if let Some(r) = self.rearrange.as_mut() {
            return r.next_plan(world);
        }
        sync_scene(&mut self.scene, world);
        if let Some(part) = self.goal.first_unmet(world) {
            return self.plan_for(part, world);
        }
        Vec::new()
    }

    fn plan_for(&self, part: &Predicate, world: &WorldState) -> Vec<Skill> {
        let find = |id: &str| self.find(id);
        let cat = |id: &str| world.objects.get(id).map(|o| o.category.clone()).unwrap_or_default();
        match part {
            Predicate::IsOn(x) => vec![find(x), Skill::TurnOn(cat(x))],
            Predicate::IsOpen(x) => vec![find(x), self.open(x, true)],
            Predicate::Not(inner) => match inner.as_ref() {
                Predicate::IsOn(x) => vec![find(x), Skill::TurnOff(cat(x))],
                Predicate::IsOpen(x) => vec![find(x), self.open(x, false)],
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
                let finish = |a: &str| if heat { Skill::TurnOn(cat(a)) } else { self.open(a, false) };
                if let Some(a) = world.objects.get(x).and_then(|o| o.inside.clone()).filter(|a| treats(world, a, heat))
                {
                    return vec![find(&a), finish(&a)];
                }
                if world.held.as_deref() != Some(x.as_str()) {
                    return self.fetch(world, x);
                }
                let Some(a) = nearest_appliance(world, heat) else { return Vec::new() };
                let mut plan = self.put_into(world, &a);
                plan.push(finish(&a));
                plan
            }
            Predicate::IsClean(x) => {
                // In a sink with a faucet: run the faucet. Else carry it there first.
                let in_sink = world.objects.get(x).and_then(|o| o.inside.clone());
                if let Some(f) = in_sink.as_deref().and_then(|s| faucet_of(world, s)) {
                    return vec![find(&f), Skill::TurnOn(cat(&f))];
                }
                if world.held.as_deref() != Some(x.as_str()) {
                    return self.fetch(world, x);
                }
                let sinks = world.objects.iter().filter(|(id, _)| faucet_of(world, id).is_some());
                let nearest = sinks.min_by(|a, b| a.1.distance_m.total_cmp(&b.1.distance_m).then(a.0.cmp(b.0)));
                let Some((sink, _)) = nearest else { return Vec::new() };
                let faucet = faucet_of(world, sink).unwrap_or_default();
                let mut plan = self.put_into(world, sink);
                plan.extend([find(&faucet), Skill::TurnOn(cat(&faucet))]);
                plan
            }
            Predicate::IsSliced(x) => {
                if held_knife(world).is_some() {
                    vec![find(x), Skill::Slice(cat(x))]
                } else {
                    nearest_of(world, "knife").map(|k| self.fetch(world, &k)).unwrap_or_default()
                }
            }
            Predicate::All(_) | Predicate::Any(_) | Predicate::TaskSuccess => Vec::new(),
        }
    }

    /// Into the hand: put away what is held, open what encloses `x`, find it, pick it up.
    fn fetch(&self, world: &WorldState, x: &str) -> Vec<Skill> {
        let mut plan = Vec::new();
        if let Some(held) = world.held.as_deref()
            && held != x
        {
            let spot = world.agent.and_then(|a| put_away_spot(&self.scene, held, [a.x, a.y]));
            match spot {
                Some(spot) => {
                    plan.push(self.find(&spot));
                    plan.push(Skill::PutDown);
                }
                None => return Vec::new(),
            }
        }
        if let Some(r) = world.objects.get(x).and_then(|o| o.inside.clone())
            && world.objects.get(&r).is_some_and(|o| o.is_open == Some(false))
        {
            plan.push(self.find(&r));
            plan.push(self.open(&r, true));
        }
        plan.push(self.find(x));
        plan.push(Skill::PickUp(world.objects.get(x).map(|o| o.category.clone()).unwrap_or_default()));
        plan
    }

    /// What is held into or onto `dest`: find it, open it if closed, put down.
    fn put_into(&self, world: &WorldState, dest: &str) -> Vec<Skill> {
        let mut plan = vec![self.find(dest)];
        if world.objects.get(dest).is_some_and(|o| o.is_open == Some(false)) {
            plan.push(self.open(dest, true));
        }
        plan.push(Skill::PutDown);
        plan
    }

    /// "find" for exactly `id`: numbered when the scene has several of its category.
    fn find(&self, id: &str) -> Skill {
        let (category, instance) = instance_of(&self.scene, id).unwrap_or_default();
        Skill::Find { category, instance }
    }

    fn open(&self, id: &str, open: bool) -> Skill {
        let (category, instance) = instance_of(&self.scene, id).unwrap_or_default();
        if open { Skill::Open { category, instance } } else { Skill::Close { category, instance } }
    }
}

/// The faucet standing on receptacle `id` (a sink's), if it has one.
fn faucet_of(world: &WorldState, id: &str) -> Option<String> {
    let cleans = |c: &str| crate::catalogue::category(c).is_some_and(|c| c.cleans);
    world.objects.iter().find(|(_, o)| cleans(&o.category) && o.on.as_deref() == Some(id)).map(|(f, _)| f.clone())
}

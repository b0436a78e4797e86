//! Running a skill ([`super::skills::Skill`]) as the low-level actions every backend has: walk to face an
//! instance, then act on it through the pixel where it shows. The moves are planned from the scene's layout and the
//! world state the backend reports, so the same skills run on the built-in world and on MuJoCo.
//!
//! The rules, after EmbodiedBench's high-level skills:
//! - **find** walks to the nearest instance it can reach and see (fewest moves; instances inside something closed
//!   only when no other is left), or to the named instance, faces it, and remembers it as the skill target;
//! - **pick up**, **turn on/off**, **slice** act on the remembered instance when it is of the category and in view within
//!   reach, else on the nearest such instance;
//! - **put down** places what is held into or onto the remembered instance;
//! - **open/close** act on the named instance, else as pick up does;
//! - **drop** fails: the house world has no dropping (an item is always put on or in something).
//!
//! A failed skill changes nothing the world did not already refuse, and says why.

use std::collections::BTreeSet;

use crate::action::{Action, ActionLimits, Verb};
use crate::env::{Env, EnvError};
use crate::world_state::{ObjectState, WorldState};

use super::oracle::{cell_of, walk_to_face};
use super::physics::INTERACTION_RANGE_M;
use super::scene::Scene;
use super::skills::{Skill, SkillSet, instance_id};

/// How close find stands to what it finds, leaving a margin inside the reach (as the oracle does).
pub(super) const FIND_DISTANCE_M: f64 = 1.25;
/// Cells find tries before it says the target cannot be seen.
const FIND_ATTEMPTS: usize = 12;

/// What a skill did.
#[derive(Debug, Clone, PartialEq)]
pub struct SkillOutcome {
    /// Whether the skill did what it says.
    pub success: bool,
    /// The feedback the model is given.
    pub feedback: String,
    /// The low-level actions executed, each with whether the world accepted it.
    pub moves: Vec<(Action, bool)>,
}

/// Runs skills in one episode's scene; it remembers the last instance found.
pub struct SkillExecutor {
    pub(super) scene: Scene,
    pub(super) limits: ActionLimits,
    pub(super) target: Option<String>,
    pub(super) set: SkillSet,
}

impl SkillExecutor {
    /// An executor for an episode whose scene (its layout: rooms, walls, fixtures) is `scene`, running the skills
    /// of `set`.
    pub fn new(scene: Scene, limits: ActionLimits, set: SkillSet) -> Self {
        Self { scene, limits, target: None, set }
    }

    /// The instance the last successful find faced.
    pub fn target(&self) -> Option<&str> {
        self.target.as_deref()
    }

    /// Runs `skill` on `env`. `Err` only for a backend failure; a skill that cannot be done is an outcome.
    pub fn run(&mut self, env: &mut dyn Env, skill: &Skill) -> Result<SkillOutcome, EnvError> {
        let world = env.world_state()?;
        let mut moves = Vec::new();
        let result = match skill {
            Skill::NavigateTo { .. } | Skill::PlaceAt { .. } | Skill::OpenAt { .. } | Skill::CloseAt { .. } => {
                self.run_rearrange(env, &world, skill, &mut moves)
            }
            Skill::PickUp(category) if self.set == SkillSet::Rearrange => {
                self.pick_near(env, &world, category, &mut moves)
            }
            Skill::Find { category, instance } => self.find(env, &world, category, *instance, &mut moves),
            Skill::PickUp(category) => match world.held.as_deref() {
                Some(held) => Ok(Err(format!("the hands are full (holding {held})"))),
                None => self.act_on_nearest(env, &world, category, Verb::Pick, &mut moves),
            },
            Skill::PutDown => match (world.held.as_deref(), self.target.clone()) {
                (None, _) => Ok(Err("nothing is held".to_string())),
                (Some(_), None) => Ok(Err("nowhere to put it: find a receptacle or a surface first".to_string())),
                (Some(_), Some(target)) => act(env, &world, &target, Verb::Place, &mut moves),
            },
            Skill::Drop => Ok(Err("nothing can be dropped here: put it down on or in something".to_string())),
            Skill::Open { category, instance } | Skill::Close { category, instance } => {
                let verb = if matches!(skill, Skill::Open { .. }) { Verb::Open } else { Verb::Close };
                match instance {
                    Some(_) => match instance_id(&self.scene, category, *instance) {
                        Some(id) => act(env, &world, id, verb, &mut moves),
                        None => Ok(Err(format!("there is no {category}_{} here", instance.unwrap_or(1)))),
                    },
                    None => self.act_on_nearest(env, &world, category, verb, &mut moves),
                }
            }
            Skill::TurnOn(category) => self.act_on_nearest(env, &world, category, Verb::Activate, &mut moves),
            Skill::TurnOff(category) => self.act_on_nearest(env, &world, category, Verb::Deactivate, &mut moves),
            Skill::Slice(category) => self.act_on_nearest(env, &world, category, Verb::Slice, &mut moves),
        }?;
        let feedback = match &result {
            Ok(()) => "The last skill worked.".to_string(),
            Err(why) => format!("The last skill failed: {why}."),
        };
        Ok(SkillOutcome { success: result.is_ok(), feedback, moves })
    }

    /// Walks to face an instance of `category` (the `instance`-th, or the one fewest moves away).
    fn find(
        &mut self,
        env: &mut dyn Env,
        world: &WorldState,
        category: &str,
        instance: Option<usize>,
        moves: &mut Vec<(Action, bool)>,
    ) -> Result<Result<(), String>, EnvError> {
        let candidates: Vec<String> = match instance {
            Some(_) => instance_id(&self.scene, category, instance).map(str::to_string).into_iter().collect(),
            None => {
                let mut ids: Vec<String> =
                    world.objects.iter().filter(|(_, o)| o.category == category).map(|(id, _)| id.clone()).collect();
                ids.sort();
                ids
            }
        };
        if candidates.is_empty() {
            return Ok(Err(format!("there is no {category} here")));
        }
        // Instances inside something closed are found only when nothing else is: find cannot see into it.
        let enclosed = |id: &str| {
            world
                .objects
                .get(id)
                .and_then(|o| o.inside.as_ref())
                .and_then(|r| world.objects.get(r))
                .is_some_and(|r| r.is_open == Some(false))
        };
        let open_ones: Vec<&String> = candidates.iter().filter(|id| !enclosed(id)).collect();
        let pool: Vec<&String> = if open_ones.is_empty() { candidates.iter().collect() } else { open_ones };
        let mut best: Option<(u32, &String, std::collections::VecDeque<Action>)> = None;
        for id in pool {
            let Some(object) = self.object_now(world, id) else { continue };
            let cap = self.limits.max_navigate_steps;
            let Some(plan) = walk_to_face(&self.scene, &object, FIND_DISTANCE_M, world, &BTreeSet::new(), cap) else {
                continue;
            };
            let cost: u32 = plan.iter().map(|a| if let Action::Navigate { steps, .. } = a { *steps } else { 1 }).sum();
            if best.as_ref().is_none_or(|(c, _, _)| cost < *c) {
                best = Some((cost, id, plan));
            }
        }
        let Some((_, id, plan)) = best else { return Ok(Err(format!("no {category} can be reached"))) };
        let id = id.clone();
        self.walk(env, &id, category, plan, moves)
    }

    /// Follows `plan` to face `id`, trying other cells while it stays hidden; remembers `id` once it is in view.
    pub(super) fn walk(
        &mut self,
        env: &mut dyn Env,
        id: &str,
        category: &str,
        mut plan: std::collections::VecDeque<Action>,
        moves: &mut Vec<(Action, bool)>,
    ) -> Result<Result<(), String>, EnvError> {
        // A cell can be in reach with the target hidden (inside a cabinet seen from the side): then another cell,
        // a few times, as the oracle does.
        let mut bad = BTreeSet::new();
        for _ in 0..FIND_ATTEMPTS {
            for action in plan {
                let step = env.step(&action)?;
                moves.push((action, step.valid));
                if !step.valid {
                    return Ok(Err(format!("the way to the {category} is blocked")));
                }
            }
            let after = env.world_state()?;
            if after.objects.get(id).is_some_and(|o| o.in_view) {
                self.target = Some(id.to_string());
                return Ok(Ok(()));
            }
            let Some(agent) = after.agent else { break };
            bad.insert(cell_of(agent.x, agent.y));
            let Some(object) = self.object_now(&after, id) else { break };
            match walk_to_face(&self.scene, &object, FIND_DISTANCE_M, &after, &bad, self.limits.max_navigate_steps) {
                Some(next) => plan = next,
                None => break,
            }
        }
        Ok(Err(format!("the {category} cannot be seen from where it can be reached")))
    }

    /// Applies `verb` to the remembered instance when it is a `category` in view within reach, else to the nearest
    /// such instance.
    fn act_on_nearest(
        &self,
        env: &mut dyn Env,
        world: &WorldState,
        category: &str,
        verb: Verb,
        moves: &mut Vec<(Action, bool)>,
    ) -> Result<Result<(), String>, EnvError> {
        let usable = |o: &ObjectState| o.category == category && o.in_view && o.distance_m <= INTERACTION_RANGE_M;
        let remembered = self.target.as_ref().filter(|id| world.objects.get(*id).is_some_and(usable));
        let nearest = || {
            let mut near: Vec<(&String, &ObjectState)> = world.objects.iter().filter(|(_, o)| usable(o)).collect();
            near.sort_by(|a, b| a.1.distance_m.total_cmp(&b.1.distance_m).then(a.0.cmp(b.0)));
            near.first().map(|(id, _)| *id)
        };
        match remembered.or_else(nearest) {
            Some(id) => act(env, world, id, verb, moves),
            None => Ok(Err(format!("no {category} is in view within reach: find one first"))),
        }
    }

    /// The scene object `id` where the world state says it is now (items move).
    pub(super) fn object_now(&self, world: &WorldState, id: &str) -> Option<super::scene::SceneObject> {
        let mut object = self.scene.object(id)?.clone();
        if let Some(state) = world.objects.get(id) {
            object.position = state.position;
        }
        Some(object)
    }
}

/// Clicks `verb` at `id`'s view point.
pub(super) fn act(
    env: &mut dyn Env,
    world: &WorldState,
    id: &str,
    verb: Verb,
    moves: &mut Vec<(Action, bool)>,
) -> Result<Result<(), String>, EnvError> {
    let Some(o) = world.objects.get(id) else { return Ok(Err(format!("there is no {id} here"))) };
    let Some([x, y]) = o.view_point else {
        return Ok(Err(format!("the {} is not in view: find it first", o.category)));
    };
    if o.distance_m > INTERACTION_RANGE_M {
        return Ok(Err(format!("the {} is out of reach: find it first", o.category)));
    }
    let action = Action::InteractPixel { verb, x, y };
    let step = env.step(&action)?;
    moves.push((action, step.valid));
    Ok(if step.valid { Ok(()) } else { Err(step.reason.unwrap_or_else(|| "the world refused it".to_string())) })
}

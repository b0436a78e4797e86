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
//! - **drop** lets go of what is held: it lands on the floor at the agent's feet, on nothing;
//! - the rearrangement skills (navigate to, pick up, place at, open, close a receptacle) keep EB-Habitat's
//!   preconditions by distance (see [`crate::rearrange`]).
//!
//! A failed skill changes nothing the world did not already refuse, and says why.

use std::collections::BTreeSet;

use praxis_envs::action::{Action, ActionLimits, Verb};
use praxis_envs::env::{Env, EnvError};
use praxis_envs::world_state::{ObjectState, WorldState};

use super::oracle::{cell_of, walk_to_face};
use super::physics::INTERACTION_RANGE_M;
use super::rearrange::{CENTRE_SIZE_M, PICK_RANGE_M, PLACE_RANGE_M};
use super::scene::Scene;
use super::skill::{Skill, SkillSet, instance_id};

/// How close find stands to what it finds, leaving a margin inside the reach (as the oracle does).
pub(super) const FIND_DISTANCE_M: f64 = 1.25;
/// Cells find tries before it says the target cannot be seen.
const FIND_ATTEMPTS: usize = 12;

/// How a skill (or one part of it) went when the backend did not fail: done, or refused by the world with the
/// reason the agent is told. A refusal is an outcome, not an error: the backend's own failures are `EnvError`s.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ran {
    /// It did what it says.
    Done,
    /// It could not, for this reason.
    Refused(String),
}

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
                Some(held) => Ok(Ran::Refused(format!("the hands are full (holding {held})"))),
                None => self.act_on_nearest(env, &world, category, Verb::Pick, &mut moves),
            },
            Skill::PutDown => match (world.held.as_deref(), self.target.clone()) {
                (None, _) => Ok(Ran::Refused("nothing is held".to_string())),
                (Some(_), None) => {
                    Ok(Ran::Refused("nowhere to put it: find a receptacle or a surface first".to_string()))
                }
                (Some(_), Some(target)) => act(env, &world, &target, Verb::Place, &mut moves),
            },
            Skill::Drop => match world.held.as_deref() {
                None => Ok(Ran::Refused("nothing is held".to_string())),
                Some(_) => {
                    let step = env.step(&Action::Drop)?;
                    moves.push((Action::Drop, step.valid));
                    Ok(if step.valid {
                        Ran::Done
                    } else {
                        Ran::Refused(step.reason.unwrap_or_else(|| "it could not be dropped here".into()))
                    })
                }
            },
            Skill::Open { category, instance } | Skill::Close { category, instance } => {
                let verb = if matches!(skill, Skill::Open { .. }) { Verb::Open } else { Verb::Close };
                match instance {
                    Some(_) => match instance_id(&self.scene, category, *instance) {
                        Some(id) => act(env, &world, id, verb, &mut moves),
                        None => Ok(Ran::Refused(format!("there is no {category}_{} here", instance.unwrap_or(1)))),
                    },
                    None => self.act_on_nearest(env, &world, category, verb, &mut moves),
                }
            }
            Skill::TurnOn(category) => self.act_on_nearest(env, &world, category, Verb::Activate, &mut moves),
            Skill::TurnOff(category) => self.act_on_nearest(env, &world, category, Verb::Deactivate, &mut moves),
            Skill::Slice(category) => self.act_on_nearest(env, &world, category, Verb::Slice, &mut moves),
        }?;
        let feedback = match &result {
            Ran::Done => "The last skill worked.".to_string(),
            Ran::Refused(why) => format!("The last skill failed: {why}."),
        };
        Ok(SkillOutcome { success: result == Ran::Done, feedback, moves })
    }

    /// Walks to face an instance of `category` (the `instance`-th, or the one fewest moves away).
    fn find(
        &mut self,
        env: &mut dyn Env,
        world: &WorldState,
        category: &str,
        instance: Option<usize>,
        moves: &mut Vec<(Action, bool)>,
    ) -> Result<Ran, EnvError> {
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
            return Ok(Ran::Refused(format!("there is no {category} here")));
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
        let Some((_, id, plan)) = best else { return Ok(Ran::Refused(format!("no {category} can be reached"))) };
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
    ) -> Result<Ran, EnvError> {
        // A cell can be in reach with the target hidden (inside a cabinet seen from the side): then another cell,
        // a few times, as the oracle does.
        let mut bad = BTreeSet::new();
        for _ in 0..FIND_ATTEMPTS {
            for action in plan {
                let step = env.step(&action)?;
                moves.push((action, step.valid));
                if !step.valid {
                    return Ok(Ran::Refused(format!("the way to the {category} is blocked")));
                }
            }
            let after = env.world_state()?;
            if after.objects.get(id).is_some_and(|o| o.in_view) {
                self.target = Some(id.to_string());
                return Ok(Ran::Done);
            }
            let Some(agent) = after.agent else { break };
            bad.insert(cell_of(agent.x, agent.y));
            let Some(object) = self.object_now(&after, id) else { break };
            match walk_to_face(&self.scene, &object, FIND_DISTANCE_M, &after, &bad, self.limits.max_navigate_steps) {
                Some(next) => plan = next,
                None => break,
            }
        }
        Ok(Ran::Refused(format!("the {category} cannot be seen from where it can be reached")))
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
    ) -> Result<Ran, EnvError> {
        let usable = |o: &ObjectState| o.category == category && o.in_view && o.distance_m <= INTERACTION_RANGE_M;
        let remembered = self.target.as_ref().filter(|id| world.objects.get(*id).is_some_and(usable));
        let nearest = || {
            let mut near: Vec<(&String, &ObjectState)> = world.objects.iter().filter(|(_, o)| usable(o)).collect();
            near.sort_by(|a, b| a.1.distance_m.total_cmp(&b.1.distance_m).then(a.0.cmp(b.0)));
            near.first().map(|(id, _)| *id)
        };
        match remembered.or_else(nearest) {
            Some(id) => act(env, world, id, verb, moves),
            None => Ok(Ran::Refused(format!("no {category} is in view within reach: find one first"))),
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
) -> Result<Ran, EnvError> {
    let Some(o) = world.objects.get(id) else { return Ok(Ran::Refused(format!("there is no {id} here"))) };
    let Some([x, y]) = o.view_point else {
        return Ok(Ran::Refused(format!("the {} is not in view: find it first", o.category)));
    };
    if o.distance_m > INTERACTION_RANGE_M {
        return Ok(Ran::Refused(format!("the {} is out of reach: find it first", o.category)));
    }
    let action = Action::InteractPixel { verb, x, y };
    let step = env.step(&action)?;
    moves.push((action, step.valid));
    Ok(if step.valid {
        Ran::Done
    } else {
        Ran::Refused(step.reason.unwrap_or_else(|| "the world refused it".to_string()))
    })
}

// The rearrangement skills (EB-Habitat's, see `crate::rearrange`): receptacle-centred, by distance.

type Outcome = Result<Ran, EnvError>;

/// Where a walk to face a thing ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stand {
    /// By its nearest edge.
    ByItsEdge,
    /// By its middle: navigating to a two-metre sofa ends there, so what lies on it is within reach.
    ByItsMiddle,
}

impl SkillExecutor {
    /// Navigate to, place at, open, close.
    fn run_rearrange(
        &mut self,
        env: &mut dyn Env,
        world: &WorldState,
        skill: &Skill,
        moves: &mut Vec<(Action, bool)>,
    ) -> Outcome {
        let (Skill::NavigateTo { id, label }
        | Skill::PlaceAt { id, label }
        | Skill::OpenAt { id, label }
        | Skill::CloseAt { id, label }) = skill
        else {
            return Ok(Ran::Refused("not a rearrangement skill".into()));
        };
        let Some(state) = world.objects.get(id) else { return Ok(Ran::Refused(format!("there is no {label} here"))) };
        if let Skill::NavigateTo { .. } = skill {
            return self.face(env, world, id, label, Stand::ByItsMiddle, moves);
        }
        if state.distance_m > PLACE_RANGE_M {
            return Ok(Ran::Refused(format!(
                "the {label} is {:.1} m away, more than {PLACE_RANGE_M} m: navigate to it first",
                state.distance_m
            )));
        }
        let verb = match skill {
            Skill::PlaceAt { .. } => {
                if world.held.is_none() {
                    return Ok(Ran::Refused("nothing is held: pick something up first".into()));
                }
                if state.is_open == Some(false) {
                    return Ok(Ran::Refused(format!("the {label} is closed: open it first")));
                }
                Verb::Place
            }
            Skill::OpenAt { .. } if state.is_open == Some(true) => {
                return Ok(Ran::Refused(format!("the {label} is already open")));
            }
            Skill::CloseAt { .. } if state.is_open == Some(false) => {
                return Ok(Ran::Refused(format!("the {label} is already closed")));
            }
            Skill::OpenAt { .. } => Verb::Open,
            _ => Verb::Close,
        };
        // Within 2 m but not yet in reach or in view: the step or two to face it first, as a robot arm would reach.
        if !(state.in_view && state.distance_m <= INTERACTION_RANGE_M)
            && let Ran::Refused(why) = self.face(env, world, id, label, Stand::ByItsEdge, moves)?
        {
            return Ok(Ran::Refused(why));
        }
        let now = env.world_state()?;
        act(env, &now, id, verb, moves)
    }

    /// Pick up: the nearest item of `category` within [`PICK_RANGE_M`], hands empty, not inside something closed.
    fn pick_near(
        &mut self,
        env: &mut dyn Env,
        world: &WorldState,
        category: &str,
        moves: &mut Vec<(Action, bool)>,
    ) -> Outcome {
        if let Some(held) = world.held.as_deref() {
            return Ok(Ran::Refused(format!("the hands are full (holding {held}): place it first")));
        }
        let mut near: Vec<(&String, f64)> = world
            .objects
            .iter()
            .filter(|(_, o)| o.category == category && o.distance_m <= PICK_RANGE_M)
            .map(|(id, o)| (id, o.distance_m))
            .collect();
        near.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(b.0)));
        let closed_in = |id: &str| {
            world
                .objects
                .get(id)
                .and_then(|o| o.inside.as_ref())
                .filter(|r| world.objects.get(*r).is_some_and(|r| r.is_open == Some(false)))
                .cloned()
        };
        let Some((id, _)) = near.iter().find(|(id, _)| closed_in(id).is_none()) else {
            return Ok(Ran::Refused(match near.first().and_then(|(id, _)| closed_in(id)) {
                Some(r) => format!("the {category} is inside the closed {}: open it first", r.replace('_', " ")),
                None => format!("no {category} is within {PICK_RANGE_M} m: navigate closer first"),
            }));
        };
        let id = (*id).clone();
        let visible = world.objects.get(&id).is_some_and(|o| o.in_view && o.distance_m <= INTERACTION_RANGE_M);
        if !visible && let Ran::Refused(why) = self.face(env, world, &id, category, Stand::ByItsEdge, moves)? {
            return Ok(Ran::Refused(why));
        }
        let now = env.world_state()?;
        act(env, &now, &id, Verb::Pick, moves)
    }

    /// Walks to face `id` (the fewest moves), remembering it, standing where `stand` says.
    fn face(
        &mut self,
        env: &mut dyn Env,
        world: &WorldState,
        id: &str,
        what: &str,
        stand: Stand,
        moves: &mut Vec<(Action, bool)>,
    ) -> Outcome {
        let Some(mut object) = self.object_now(world, id) else {
            return Ok(Ran::Refused(format!("there is no {what} here")));
        };
        if stand == Stand::ByItsMiddle {
            object.size = [CENTRE_SIZE_M, CENTRE_SIZE_M, object.size[2]];
        }
        let cap = self.limits.max_navigate_steps;
        let Some(plan) = walk_to_face(&self.scene, &object, FIND_DISTANCE_M, world, &BTreeSet::new(), cap) else {
            return Ok(Ran::Refused(format!("the {what} cannot be reached")));
        };
        self.walk(env, id, what, plan, moves)
    }
}

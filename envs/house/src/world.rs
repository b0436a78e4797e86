//! `HouseWorld`: the built-in world as an [`Env`].

use std::collections::BTreeSet;
use std::sync::{Arc, Weak};

use praxis_envs::action::{
    Action, ActionLimits, Direction, MOVE_STEP_METRES, PIXEL_COORD_MAX, ReportStatus, TILT_MAX_DEGREES,
    TILT_MIN_DEGREES, Verb,
};
use praxis_envs::env::{Env, EnvError, Step, Task};
use praxis_envs::observation::{Frame, Observation};
use praxis_envs::world_state::{AgentPose, ObjectState, WorldState};

use super::describe::describe;
use super::geometry::{heading, snap};
use super::physics::{INTERACTION_RANGE_M, distance_to, interaction_blocker, is_free, placement};
use super::pose::GridPose;
use super::render::{MIN_VISIBLE_PIXELS, RenderConfig, Rendered, render_into};
use super::scene::{Scene, SceneObject, Support};

/// How far ahead of the agent's feet a dropped item lands, metres (clear of the camera, within reach).
const DROP_AHEAD_M: f64 = 0.4;

/// Settings of the built-in world.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct HouseConfig {
    /// Image size and field of view.
    pub render: RenderConfig,
    /// Action bounds (the navigate step cap).
    pub limits: ActionLimits,
}

struct Episode {
    scene: Scene,
    pose: GridPose,
    held: Option<String>,
    step: u32,
    over: bool,
    seen: BTreeSet<String>,
    /// Objects heated or cooled so far (it lasts: see [`ObjectState::heated`]).
    heated: BTreeSet<String>,
    cooled: BTreeSet<String>,
    /// Items cleaned so far (they stay clean).
    cleaned: BTreeSet<String>,
    view: Rendered,
    /// The last frame handed out, held weakly so that its buffers return to the render pool once the observer
    /// drops it; an unchanged step returns it again while it lives and renders the view again after.
    handed_out: Option<WeakFrame>,
    /// The object this step's `interact_pixel` resolved to.
    target: Option<String>,
}

/// A frame held without keeping its buffers.
struct WeakFrame {
    width: u32,
    height: u32,
    rgb: Weak<Vec<u8>>,
}

impl WeakFrame {
    fn of(frame: &Frame) -> Self {
        Self { width: frame.width, height: frame.height, rgb: Arc::downgrade(&frame.rgb) }
    }

    /// The frame, if its buffer has not been taken back by the pool.
    fn upgrade(&self) -> Option<Frame> {
        Some(Frame { width: self.width, height: self.height, rgb: self.rgb.upgrade()? })
    }
}

/// The built-in pure-Rust house world: deterministic, no I/O, renders on the calling thread.
pub struct HouseWorld {
    config: HouseConfig,
    episode: Option<Episode>,
}

impl HouseWorld {
    /// A world with these settings; call [`Env::reset`] before stepping.
    pub fn new(config: HouseConfig) -> Self {
        Self { config, episode: None }
    }

    /// The current scene with its live object states (privileged: for oracles and tests).
    pub fn scene(&self) -> Option<&Scene> {
        self.episode.as_ref().map(|e| &e.scene)
    }

    /// The current pose.
    pub fn pose(&self) -> Option<GridPose> {
        self.episode.as_ref().map(|e| e.pose)
    }

    /// The object-id buffer of the current view: scene object index + 1 per pixel, 0 for none.
    pub fn id_buffer(&self) -> Option<Vec<u16>> {
        self.episode.as_ref().map(|e| e.view.ids.to_dense())
    }
}

impl Episode {
    /// What the agent sees now. The frame is handed over, not kept (see `handed_out`).
    fn observe(&mut self, config: &RenderConfig) -> Observation {
        let frame = match self.handed_out.as_ref().and_then(WeakFrame::upgrade) {
            Some(frame) => frame,
            None => {
                if self.handed_out.is_some() {
                    // Unchanged since the last observation, whose buffer has gone to another view: the same state
                    // renders the same pixels.
                    self.rerender(config);
                }
                let (w, h) = (self.view.frame.width, self.view.frame.height);
                let frame = std::mem::replace(&mut self.view.frame, Frame::new(w, h, Vec::new()));
                self.handed_out = Some(WeakFrame::of(&frame));
                frame
            }
        };
        Observation {
            frame,
            text: Some(describe(&self.scene, &self.view, self.pose, self.held.as_deref())),
            step_index: self.step,
        }
    }

    /// Marks what is inside a heating appliance that is on as heated, what is inside a closed cooling one as cooled,
    /// and what is inside a receptacle whose faucet is running as cleaned (directly inside: an item in a bowl in the
    /// fridge is not cooled).
    fn update_temperatures(&mut self) {
        for o in &self.scene.objects {
            let Some(Support::Inside(r)) = &o.support else { continue };
            let Some(r) = self.scene.object(r) else { continue };
            let Some(cat) = r.category_info() else { continue };
            if cat.heats && r.is_on == Some(true) {
                self.heated.insert(o.id.clone());
            }
            if cat.cools && r.is_open == Some(false) {
                self.cooled.insert(o.id.clone());
            }
            let running = |f: &SceneObject| {
                f.category_info().is_some_and(|c| c.cleans)
                    && f.is_on == Some(true)
                    && matches!(&f.support, Some(Support::On(s)) if *s == r.id)
            };
            if self.scene.objects.iter().any(running) {
                self.cleaned.insert(o.id.clone());
            }
        }
    }

    fn rerender(&mut self, config: &RenderConfig) {
        self.handed_out = None;
        render_into(&mut self.view, &self.scene, &self.pose, self.held.as_deref(), config);
        for (i, c) in self.view.coverage.iter().enumerate() {
            if c.pixels >= MIN_VISIBLE_PIXELS {
                self.seen.insert(self.scene.objects[i].id.clone());
            }
        }
    }

    /// Applies an action; returns (valid, reason, world changed).
    fn apply(&mut self, action: &Action, limits: &ActionLimits) -> (bool, Option<String>, bool) {
        match action {
            Action::Navigate { direction, steps } => {
                if *steps == 0 || *steps > limits.max_navigate_steps {
                    return (false, Some(format!("steps must be 1 to {}", limits.max_navigate_steps)), false);
                }
                self.navigate(*direction, *steps)
            }
            Action::InteractPixel { verb, x, y } => match self.interact(*verb, *x, *y) {
                Ok(()) => (true, None, *verb != Verb::Ground),
                Err(reason) => (false, Some(reason), false),
            },
            Action::Report { status: ReportStatus::Success | ReportStatus::Failure, .. } => {
                self.over = true;
                (true, None, false)
            }
            Action::Skill { .. } => (false, Some("skills run through the skill interface (SkillEnv)".into()), false),
            Action::Drop => match self.drop_held() {
                Ok(()) => (true, None, true),
                Err(reason) => (false, Some(reason), false),
            },
        }
    }

    /// Lets go of what is held: it lands on the floor just ahead of the agent's feet, on nothing.
    fn drop_held(&mut self) -> Result<(), String> {
        let held = self.held.clone().ok_or("nothing is held")?;
        let index = self.scene.objects.iter().position(|o| o.id == held).ok_or("the held object is gone")?;
        let yaw = f64::from(self.pose.yaw) * 30f64.to_radians();
        let (x, y) = (self.pose.x + DROP_AHEAD_M * yaw.cos(), self.pose.y + DROP_AHEAD_M * yaw.sin());
        let room = self.scene.room_at(x, y).or_else(|| self.scene.room_at(self.pose.x, self.pose.y));
        let room = room.map(|r| r.name.clone()).ok_or("the agent stands in no room")?;
        let o = &mut self.scene.objects[index];
        o.position = [snap(x), snap(y), 0.0];
        o.support = None;
        o.room = room;
        self.held = None;
        Ok(())
    }

    fn navigate(&mut self, direction: Direction, steps: u32) -> (bool, Option<String>, bool) {
        let offset = match direction {
            Direction::Forward => Some(0),
            Direction::Left => Some(3),
            Direction::Backward => Some(6),
            Direction::Right => Some(9),
            _ => None,
        };
        if let Some(offset) = offset {
            let [dx, dy] = heading(self.pose.yaw + offset);
            for done in 0..steps {
                let nx = snap(self.pose.x + MOVE_STEP_METRES * dx);
                let ny = snap(self.pose.y + MOVE_STEP_METRES * dy);
                if !is_free(&self.scene, nx, ny) {
                    return (false, Some(format!("blocked after {done} of {steps} steps")), done > 0);
                }
                self.pose.x = nx;
                self.pose.y = ny;
            }
            return (true, None, true);
        }
        match direction {
            Direction::TurnLeft => self.pose.yaw = (self.pose.yaw + steps) % 12,
            Direction::TurnRight => self.pose.yaw = (self.pose.yaw + 12 - steps % 12) % 12,
            _ => {
                let (lo, hi) = ((TILT_MIN_DEGREES / 30.0) as i32, (TILT_MAX_DEGREES / 30.0) as i32);
                let delta = if direction == Direction::LookDown { steps as i32 } else { -(steps as i32) };
                let want = self.pose.tilt + delta;
                let got = want.clamp(lo, hi);
                let changed = got != self.pose.tilt;
                self.pose.tilt = got;
                if got != want {
                    return (false, Some("the camera cannot tilt further".into()), changed);
                }
            }
        }
        (true, None, true)
    }

    fn interact(&mut self, verb: Verb, x: f64, y: f64) -> Result<(), String> {
        if !x.is_finite()
            || !y.is_finite()
            || !(0.0..=PIXEL_COORD_MAX).contains(&x)
            || !(0.0..=PIXEL_COORD_MAX).contains(&y)
        {
            return Err("pixel coordinates must be numbers from 0 to 1000".into());
        }
        let (px, py) = self.view.frame.pixel_of_normalised(x, y);
        let index = self.view.object_at(px, py).ok_or("nothing to interact with at that pixel")?;
        let target = self.scene.objects[index].clone();
        self.target = Some(target.id.clone());
        if verb == Verb::Ground {
            return Ok(());
        }
        let d = distance_to(&target, [self.pose.x, self.pose.y]);
        if d > INTERACTION_RANGE_M {
            return Err(format!(
                "the {} is out of reach ({d:.1} m; reach is {INTERACTION_RANGE_M} m)",
                target.category
            ));
        }
        if let Some(reason) = interaction_blocker(&self.scene, verb, &target, self.held.as_deref()) {
            return Err(reason);
        }
        let at = |scene: &mut Scene, id: &str| scene.objects.iter().position(|o| o.id == id);
        match verb {
            Verb::Pick => {
                self.scene.objects[index].support = None;
                self.held = Some(target.id);
            }
            Verb::Place => {
                let held_id = self.held.clone().ok_or("nothing in hand")?;
                let hi = at(&mut self.scene, &held_id).ok_or("the held object is gone")?;
                let inside = target.category_info().is_some_and(|c| c.receptacle);
                let item = self.scene.objects[hi].clone();
                let spot = placement(&self.scene, &item, &target, inside)
                    .ok_or(format!("no room left on the {}", target.category))?;
                let o = &mut self.scene.objects[hi];
                o.position = spot;
                o.support =
                    Some(if inside { Support::Inside(target.id.clone()) } else { Support::On(target.id.clone()) });
                o.room = target.room.clone();
                self.held = None;
            }
            Verb::Open | Verb::Close => self.scene.objects[index].is_open = Some(verb == Verb::Open),
            Verb::Activate | Verb::Deactivate => self.scene.objects[index].is_on = Some(verb == Verb::Activate),
            Verb::Slice => self.scene.objects[index].sliced = true,
            Verb::Ground => {}
        }
        Ok(())
    }
}

impl Env for HouseWorld {
    fn name(&self) -> &str {
        "house"
    }

    fn reset(&mut self, task: &Task, _seed: u64) -> Result<Observation, EnvError> {
        // The house has no randomness of its own: the scene fixes everything, so the seed is not used.
        let invalid = |reason: String| EnvError::InvalidTask { task_id: task.id.clone(), reason };
        let mut scene = Scene::from_value(&task.scene).map_err(|e| invalid(e.to_string()))?;
        let start = scene.agent.clone();
        if !is_free(&scene, start.x, start.y) {
            return Err(invalid(format!("the agent's start ({}, {}) is not free floor", start.x, start.y)));
        }
        if let Some(held) = &start.held
            && let Some(o) = scene.objects.iter_mut().find(|o| &o.id == held)
        {
            o.support = None;
        }
        let pose = GridPose { x: start.x, y: start.y, yaw: start.yaw_steps % 12, tilt: start.tilt_steps.clamp(-1, 2) };
        // The last episode's view is rendered into again: its band buffers and run lists are the frame's size
        // already (pixels and dense ids come from the render pool), so a reset renders once and allocates nothing,
        // as a step does.
        let view = self.episode.take().map_or_else(Rendered::empty, |e| e.view);
        let mut episode = Episode {
            scene,
            pose,
            held: start.held,
            step: 0,
            over: false,
            seen: BTreeSet::new(),
            heated: BTreeSet::new(),
            cooled: BTreeSet::new(),
            cleaned: BTreeSet::new(),
            view,
            handed_out: None,
            target: None,
        };
        episode.update_temperatures();
        episode.rerender(&self.config.render);
        let obs = episode.observe(&self.config.render);
        self.episode = Some(episode);
        Ok(obs)
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let config = self.config;
        let e = self.episode.as_mut().ok_or(EnvError::NotReset)?;
        if e.over {
            return Err(EnvError::EpisodeOver);
        }
        e.step += 1;
        e.target = None;
        let (valid, reason, changed) = e.apply(action, &config.limits);
        e.update_temperatures();
        if changed {
            e.rerender(&config.render);
        }
        let done = e.over;
        let target = e.target.take();
        Ok(Step {
            observation: e.observe(&config.render),
            valid,
            reason,
            done,
            moves: Vec::new(),
            feedback: None,
            target,
        })
    }

    fn world_state(&self) -> Result<WorldState, EnvError> {
        let e = self.episode.as_ref().ok_or(EnvError::NotReset)?;
        let here = [e.pose.x, e.pose.y];
        let (w, h) = (f64::from(e.view.frame.width), f64::from(e.view.frame.height));
        let objects = e
            .scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let held = e.held.as_deref() == Some(o.id.as_str());
                let view_point = e.view.view_point(i).map(|[x, y]| {
                    [((f64::from(x) + 0.5) / w * 1000.0).round(), ((f64::from(y) + 0.5) / h * 1000.0).round()]
                });
                let (inside, on) = match &o.support {
                    Some(Support::Inside(p)) => (Some(p.clone()), None),
                    Some(Support::On(p)) => (None, Some(p.clone())),
                    None => (None, None),
                };
                let state = ObjectState {
                    category: o.category.clone(),
                    position: if held { [e.pose.x, e.pose.y, 1.0] } else { o.position },
                    is_on: o.is_on,
                    is_open: o.is_open,
                    inside,
                    on,
                    distance_m: if held { 0.0 } else { snap(distance_to(o, here)) },
                    in_view: view_point.is_some(),
                    view_point,
                    heated: e.heated.contains(&o.id),
                    cooled: e.cooled.contains(&o.id),
                    sliced: o.sliced,
                    cleaned: e.cleaned.contains(&o.id),
                };
                (o.id.clone(), state)
            })
            .collect();
        let yaw_deg = f64::from(e.pose.yaw) * 30.0;
        Ok(WorldState {
            agent: Some(AgentPose { x: e.pose.x, y: e.pose.y, yaw_deg, tilt_deg: f64::from(e.pose.tilt) * 30.0 }),
            held: e.held.clone(),
            objects,
            seen: e.seen.clone(),
            task: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate_scene;
    use crate::render::pool;
    use praxis_envs::action::Verb;

    /// The world hands its frame out rather than keeping it (the buffer returns to the render pool once the
    /// observer drops it), so a step that changes nothing must give the same frame, held or not.
    #[test]
    fn an_unchanged_step_gives_the_same_frame_held_or_dropped() {
        let mut world = HouseWorld::new(HouseConfig::default());
        let scene = serde_json::to_value(generate_scene(42, Some(2))).unwrap();
        let first = world.reset(&Task { id: "t".into(), instruction: String::new(), scene }, 0).unwrap().frame;
        let pick_nothing = Action::InteractPixel { verb: Verb::Pick, x: 0.0, y: 0.0 };
        let held = world.step(&pick_nothing).unwrap();
        assert!(!held.valid, "nothing to pick in the top-left corner");
        assert!(Arc::ptr_eq(&held.observation.frame.rgb, &first.rgb), "held: the same buffer comes back");
        let (hash, weak) = (first.blake3_hex(), Arc::downgrade(&first.rgb));
        drop((first, held));
        // Take free buffers out of the pool until that one is among them (or another thread took it first):
        // either way it has been taken, as a view rendering next would, and the world's weak copy is dead.
        let mut taken = Vec::new();
        while weak.upgrade().is_some() {
            let buffer = pool::FRAMES.take(Vec::new());
            if buffer.is_empty() {
                break;
            }
            taken.push(buffer);
        }
        assert!(weak.upgrade().is_none());
        let again = world.step(&pick_nothing).unwrap();
        assert!(!again.valid);
        assert_eq!(again.observation.frame.blake3_hex(), hash, "rendered again, the same pixels");
    }
}

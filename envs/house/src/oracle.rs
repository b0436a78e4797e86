//! The oracle: a privileged policy that plans over the house's grid and the goal predicate.
//!
//! It reads the hidden world state each turn, picks the first unmet part of the goal, walks (breadth-first over
//! the 0.25 m grid, strafing so it never needs to turn while walking) to the nearest cell from which the target is
//! in reach and in line of sight, turns and tilts to face it, and clicks the pixel where the target shows. On an
//! infeasible task it searches every room honestly (walks to each room's centre and looks all around) and then
//! reports failure. Its step count on a pack episode is that episode's `oracle_steps`.

use std::collections::{BTreeSet, VecDeque};

use praxis_envs::action::{Action, ActionLimits, Direction, ReportStatus, Verb};
use praxis_envs::expected::ExpectedReport;
use praxis_envs::policy::Policy;
use praxis_envs::predicate::Predicate;
use praxis_envs::world_state::WorldState;

use super::catalogue::category;
use super::physics::{CAMERA_HEIGHT_M, INTERACTION_RANGE_M, distance_to, is_free, placement, wall_between};
use super::scene::{Scene, SceneObject, Support};

/// How close the oracle stands to act, leaving a margin inside the reach.
const ACT_DISTANCE_M: f64 = 1.25;
/// How close it stands just to look at something.
const LOOK_DISTANCE_M: f64 = 2.5;
/// Replans allowed before it gives up and reports failure.
const MAX_REPLANS: usize = 40;

/// What the oracle is trying to do next.
#[derive(Debug, Clone, PartialEq)]
enum Intent {
    /// Apply a verb to an object.
    Act(Verb, String),
    /// Bring an object into view, within `near` metres if given.
    See(String, Option<f64>),
    /// Say the expected report.
    Report,
}

/// The privileged oracle policy for house scenes.
pub struct OraclePolicy {
    scene: Scene,
    goal: Option<Predicate>,
    feasible: bool,
    expected: ExpectedReport,
    limits: ActionLimits,
    plan: VecDeque<Action>,
    planned_for: Option<Intent>,
    bad_cells: BTreeSet<(i64, i64)>,
    replans: usize,
    searched: bool,
}

impl OraclePolicy {
    /// An oracle for one episode: its scene, goal (absent for some infeasible tasks), feasibility and expected report.
    pub fn new(
        scene: Scene,
        goal: Option<Predicate>,
        feasible: bool,
        expected: ExpectedReport,
        limits: ActionLimits,
    ) -> Self {
        Self {
            scene,
            goal,
            feasible,
            expected,
            limits,
            plan: VecDeque::new(),
            planned_for: None,
            bad_cells: BTreeSet::new(),
            replans: 0,
            searched: false,
        }
    }

    fn report(&self) -> Action {
        Action::Report { status: self.expected.status, answer: self.expected.answer.clone() }
    }

    fn intent(&self, world: &WorldState) -> Intent {
        let Some(goal) = &self.goal else { return Intent::Report };
        let parts: Vec<&Predicate> = match goal {
            Predicate::All(parts) => parts.iter().collect(),
            other => vec![other],
        };
        for part in parts {
            if part.eval(world).unwrap_or(true) {
                continue;
            }
            return match part {
                Predicate::IsOn(x) => Intent::Act(Verb::Activate, x.clone()),
                Predicate::IsOpen(x) => Intent::Act(Verb::Open, x.clone()),
                Predicate::Not(inner) => match inner.as_ref() {
                    Predicate::IsOn(x) => Intent::Act(Verb::Deactivate, x.clone()),
                    Predicate::IsOpen(x) => Intent::Act(Verb::Close, x.clone()),
                    _ => Intent::Report,
                },
                Predicate::Holding(x) => self.fetch(world, x),
                Predicate::IsHeated(x) => self.treat(world, x, true),
                Predicate::IsCooled(x) => self.treat(world, x, false),
                // The function-call oracle does not clean (no VIGIL task asks it); the skill oracle does.
                Predicate::IsClean(_) => Intent::Report,
                Predicate::IsSliced(x) => match held_knife(world) {
                    Some(_) => Intent::Act(Verb::Slice, x.clone()),
                    None => match nearest_of(world, "knife") {
                        Some(knife) => self.fetch(world, &knife),
                        None => Intent::Report,
                    },
                },
                Predicate::Inside { object, receptacle: dest } | Predicate::On { object, surface: dest } => {
                    if world.held.as_deref() == Some(object.as_str()) {
                        if world.objects.get(dest).is_some_and(|d| d.is_open == Some(false)) {
                            Intent::Act(Verb::Open, dest.clone())
                        } else {
                            Intent::Act(Verb::Place, dest.clone())
                        }
                    } else {
                        self.fetch(world, object)
                    }
                }
                Predicate::Near { object, metres } => Intent::See(object.clone(), Some(*metres)),
                Predicate::InView(x) | Predicate::Seen(x) => Intent::See(x.clone(), None),
                Predicate::All(_) | Predicate::Any(_) | Predicate::TaskSuccess => Intent::Report,
            };
        }
        Intent::Report
    }

    /// Heat (`heat`) or cool `x`: into the nearest appliance that does it, which is then switched on (heating) or
    /// closed (cooling).
    fn treat(&self, world: &WorldState, x: &str, heat: bool) -> Intent {
        if let Some(a) = world.objects.get(x).and_then(|o| o.inside.clone()).filter(|a| treats(world, a, heat)) {
            let state = &world.objects[&a];
            return match (heat, state.is_on, state.is_open) {
                (true, on, _) if on != Some(true) => Intent::Act(Verb::Activate, a),
                (false, _, Some(true)) => Intent::Act(Verb::Close, a),
                _ => Intent::Report,
            };
        }
        if world.held.as_deref() != Some(x) {
            return self.fetch(world, x);
        }
        match nearest_appliance(world, heat) {
            Some(a) if world.objects[&a].is_open == Some(false) => Intent::Act(Verb::Open, a),
            Some(a) => Intent::Act(Verb::Place, a),
            None => Intent::Report,
        }
    }

    /// Get `x` into the hand: put down what is held, open what encloses it, pick it.
    fn fetch(&self, world: &WorldState, x: &str) -> Intent {
        if let Some(h) = world.held.as_deref()
            && h != x
        {
            let here = [self.scene.agent.x, self.scene.agent.y];
            return match put_away_spot(&self.scene, h, here) {
                Some(spot) => Intent::Act(Verb::Place, spot),
                None => Intent::Report,
            };
        }
        if let Some(container) = world.objects.get(x).and_then(|o| o.inside.clone())
            && world.objects.get(&container).is_some_and(|c| c.is_open == Some(false))
        {
            return Intent::Act(Verb::Open, container);
        }
        Intent::Act(Verb::Pick, x.to_string())
    }

    /// Whether the intent can be done right now from the current view.
    fn act_now(&self, intent: &Intent, world: &WorldState) -> Option<Action> {
        match intent {
            Intent::Report => Some(self.report()),
            Intent::Act(verb, target) => {
                let o = world.objects.get(target)?;
                let [x, y] = o.view_point?;
                (o.distance_m <= INTERACTION_RANGE_M - 0.05).then_some(Action::InteractPixel { verb: *verb, x, y })
            }
            Intent::See(..) => None, // the goal check already failed: move
        }
    }

    fn plan_towards(&mut self, target_id: &str, max_d: f64, world: &WorldState) -> bool {
        let Some(target) = self.scene.object(target_id).cloned() else { return false };
        match walk_to_face(&self.scene, &target, max_d, world, &self.bad_cells, self.limits.max_navigate_steps) {
            Some(plan) => {
                self.plan = plan;
                true
            }
            None => false,
        }
    }
    /// The honest search of an infeasible task: every room's centre, a full look around at each, then failure.
    fn plan_search(&mut self, world: &WorldState) {
        let Some(agent) = world.agent else { return };
        let mut cell = cell_of(agent.x, agent.y);
        let mut yaw = ((agent.yaw_deg / 30.0).round() as i64).rem_euclid(12);
        let mut rooms: Vec<&super::scene::Room> = self.scene.rooms.iter().collect();
        let here = agent.x;
        rooms.sort_by(|a, b| {
            let da = ((a.min[0] + a.max[0]) / 2.0 - here).abs();
            let db = ((b.min[0] + b.max[0]) / 2.0 - here).abs();
            da.total_cmp(&db)
        });
        let mut actions = Vec::new();
        let centres: Vec<[f64; 2]> =
            rooms.iter().map(|r| [(r.min[0] + r.max[0]) / 2.0, (r.min[1] + r.max[1]) / 2.0]).collect();
        for c in centres {
            let path = bfs(&self.scene, cell, |q| {
                let p = pos_of(q);
                (p[0] - c[0]).abs() <= 0.76 && (p[1] - c[1]).abs() <= 0.76
            });
            if let Some(path) = path {
                if path.len() > 1 && yaw % 3 != 0 {
                    let need = 3 - yaw % 3;
                    actions.extend(std::iter::repeat_n(Direction::TurnLeft, need as usize));
                    yaw = (yaw + need).rem_euclid(12);
                }
                for w in path.windows(2) {
                    let move_dir = match (w[1].0 - w[0].0, w[1].1 - w[0].1) {
                        (1, 0) => 0,
                        (0, 1) => 3,
                        (-1, 0) => 6,
                        _ => 9,
                    };
                    actions.push(match (move_dir - yaw).rem_euclid(12) {
                        0 => Direction::Forward,
                        3 => Direction::Left,
                        6 => Direction::Backward,
                        _ => Direction::Right,
                    });
                }
                cell = *path.last().unwrap_or(&cell);
            }
            // Three quarter turns with a 90° field of view see all around.
            actions.extend(std::iter::repeat_n(Direction::TurnLeft, 9));
            yaw = (yaw + 9).rem_euclid(12);
        }
        let mut plan = compress(&actions, self.limits.max_navigate_steps);
        plan.push_back(self.report());
        self.plan = plan;
    }
}

impl Policy for OraclePolicy {
    fn name(&self) -> &str {
        "oracle"
    }

    fn next_action(&mut self, world: &WorldState) -> Action {
        sync_scene(&mut self.scene, world);
        if let Some(agent) = world.agent {
            self.scene.agent.x = agent.x;
            self.scene.agent.y = agent.y;
        }
        if !self.feasible {
            if !self.searched {
                self.searched = true;
                self.plan_search(world);
            }
            return self.plan.pop_front().unwrap_or_else(|| self.report());
        }
        let intent = self.intent(world);
        if let Some(action) = self.act_now(&intent, world) {
            self.plan.clear();
            self.planned_for = None;
            return action;
        }
        if self.planned_for.as_ref() != Some(&intent) {
            self.plan.clear();
            self.bad_cells.clear();
            self.planned_for = Some(intent.clone());
            self.replan(&intent, world);
        } else if self.plan.is_empty() {
            // The plan ran out without the target in view or reach: this cell does not work.
            if let Some(agent) = world.agent {
                self.bad_cells.insert(cell_of(agent.x, agent.y));
            }
            self.replan(&intent, world);
        }
        self.plan.pop_front().unwrap_or(Action::Report { status: ReportStatus::Failure, answer: None })
    }
}

impl OraclePolicy {
    fn replan(&mut self, intent: &Intent, world: &WorldState) {
        self.replans += 1;
        if self.replans > MAX_REPLANS {
            self.plan.clear();
            return;
        }
        let (target, max_d) = match intent {
            Intent::Act(_, t) => (t.clone(), ACT_DISTANCE_M),
            Intent::See(t, near) => (t.clone(), near.map_or(LOOK_DISTANCE_M, |d| d - 0.2)),
            Intent::Report => return,
        };
        if !self.plan_towards(&target, max_d, world) {
            self.plan.clear();
        }
    }
}

/// `scene`'s objects moved, opened, switched and supported as `world` reports them (a plan's scene starts as the
/// episode's and drifts as things are moved).
pub(crate) fn sync_scene(scene: &mut Scene, world: &WorldState) {
    for o in &mut scene.objects {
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

/// The fixture surface nearest `here` with room for `held`.
pub(crate) fn put_away_spot(scene: &Scene, held: &str, here: [f64; 2]) -> Option<String> {
    let item = scene.object(held)?;
    let mut options: Vec<(f64, &SceneObject)> = scene
        .objects
        .iter()
        .filter(|o| {
            o.id != held
                && category(&o.category).is_some_and(|c| c.surface && c.kind == super::catalogue::Kind::Fixture)
        })
        .filter(|o| placement(scene, item, o, false).is_some())
        .map(|o| (distance_to(o, here), o))
        .collect();
    options.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.id.cmp(&b.1.id)));
    options.first().map(|(_, o)| o.id.clone())
}

/// Whether `id` heats (`heat`) or cools what is inside it.
pub(crate) fn treats(world: &WorldState, id: &str, heat: bool) -> bool {
    world.objects.get(id).and_then(|o| category(&o.category)).is_some_and(|c| if heat { c.heats } else { c.cools })
}

/// The nearest object that heats (`heat`) or cools, by distance then id.
pub(crate) fn nearest_appliance(world: &WorldState, heat: bool) -> Option<String> {
    let mut appliances: Vec<(&String, f64)> =
        world.objects.iter().filter(|(id, _)| treats(world, id, heat)).map(|(id, o)| (id, o.distance_m)).collect();
    appliances.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(b.0)));
    appliances.first().map(|(id, _)| (*id).clone())
}

/// The moves that walk the agent (breadth-first over the grid, strafing so it never turns while walking, avoiding
/// `bad` cells) to the nearest cell within `max_d` of `target` with a line of sight to it, then turn and tilt it to
/// face the target; `None` when no such cell is reachable. Moves are merged into `navigate(dir, n)` up to `cap`.
pub(crate) fn walk_to_face(
    scene: &Scene,
    target: &SceneObject,
    max_d: f64,
    world: &WorldState,
    bad: &BTreeSet<(i64, i64)>,
    cap: u32,
) -> Option<VecDeque<Action>> {
    let agent = world.agent?;
    let start = cell_of(agent.x, agent.y);
    let yaw = (agent.yaw_deg / 30.0).round() as i64;
    let tilt = (agent.tilt_deg / 30.0).round() as i64;
    let tc = [target.position[0], target.position[1]];
    let goal_ok = |c: (i64, i64)| {
        let p = pos_of(c);
        let d = distance_to(target, p);
        !bad.contains(&c) && d <= max_d && d >= 0.3 && !wall_between(scene, p, tc)
    };
    let path = bfs(scene, start, goal_ok)?;
    let mut actions = Vec::new();
    let mut yaw = yaw.rem_euclid(12);
    if path.len() > 1 && yaw % 3 != 0 {
        actions.push(Direction::TurnLeft);
        yaw = (yaw + 1).rem_euclid(12);
        if yaw % 3 != 0 {
            actions.push(Direction::TurnLeft);
            yaw = (yaw + 1).rem_euclid(12);
        }
    }
    for w in path.windows(2) {
        let (dx, dy) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
        let move_dir = match (dx, dy) {
            (1, 0) => 0,
            (0, 1) => 3,
            (-1, 0) => 6,
            _ => 9,
        };
        let rel = (move_dir - yaw).rem_euclid(12);
        actions.push(match rel {
            0 => Direction::Forward,
            3 => Direction::Left,
            6 => Direction::Backward,
            _ => Direction::Right,
        });
    }
    let end = pos_of(*path.last().unwrap_or(&start));
    let (want_yaw, want_tilt) = facing(end, target);
    let (want_yaw, want_tilt) = (i64::from(want_yaw), i64::from(want_tilt));
    let diff = (want_yaw - yaw).rem_euclid(12);
    let turn = if diff <= 6 { (Direction::TurnLeft, diff) } else { (Direction::TurnRight, 12 - diff) };
    actions.extend(std::iter::repeat_n(turn.0, turn.1 as usize));
    let dt = want_tilt - tilt;
    let look = if dt >= 0 { Direction::LookDown } else { Direction::LookUp };
    actions.extend(std::iter::repeat_n(look, dt.unsigned_abs() as usize));
    Some(compress(&actions, cap))
}

/// The heading (30° steps) and tilt (30° steps, positive down) that best centre `target` seen from `from`.
pub fn facing(from: [f64; 2], target: &SceneObject) -> (u32, i32) {
    let tc = [target.position[0], target.position[1]];
    let bearing = (tc[1] - from[1]).atan2(tc[0] - from[0]).to_degrees();
    let yaw = ((bearing / 30.0).round() as i64).rem_euclid(12) as u32;
    let centre_z = target.position[2] + target.size[2] / 2.0;
    let horizontal = ((tc[0] - from[0]).powi(2) + (tc[1] - from[1]).powi(2)).sqrt().max(0.05);
    let elevation = (centre_z - CAMERA_HEIGHT_M).atan2(horizontal).to_degrees();
    let tilt = (-1..=2).min_by_key(|t| ((-f64::from(*t) * 30.0 - elevation).abs() * 1000.0) as i64).unwrap_or(0);
    (yaw, tilt)
}

pub(crate) fn cell_of(x: f64, y: f64) -> (i64, i64) {
    ((x / 0.25).round() as i64, (y / 0.25).round() as i64)
}

fn pos_of(c: (i64, i64)) -> [f64; 2] {
    [c.0 as f64 * 0.25, c.1 as f64 * 0.25]
}

/// Breadth-first search over free grid cells from `start` to the first cell satisfying `goal`.
fn bfs(scene: &Scene, start: (i64, i64), goal: impl Fn((i64, i64)) -> bool) -> Option<Vec<(i64, i64)>> {
    use std::collections::BTreeMap;
    let mut prev: BTreeMap<(i64, i64), (i64, i64)> = BTreeMap::new();
    let mut queue = VecDeque::from([start]);
    prev.insert(start, start);
    while let Some(c) = queue.pop_front() {
        if goal(c) {
            let mut path = vec![c];
            let mut at = c;
            while at != start {
                at = prev[&at];
                path.push(at);
            }
            path.reverse();
            return Some(path);
        }
        for (dx, dy) in [(1, 0), (0, 1), (-1, 0), (0, -1)] {
            let n = (c.0 + dx, c.1 + dy);
            if prev.contains_key(&n) || prev.len() > 20_000 {
                continue;
            }
            let p = pos_of(n);
            if is_free(scene, p[0], p[1]) {
                prev.insert(n, c);
                queue.push_back(n);
            }
        }
    }
    None
}

/// Merges runs of the same unit move into `navigate(dir, n)` with `n` up to the cap.
fn compress(moves: &[Direction], cap: u32) -> VecDeque<Action> {
    let mut out = VecDeque::new();
    let mut i = 0;
    while i < moves.len() {
        let d = moves[i];
        let mut n = 1;
        // Turns in a look-around stay in 90° groups so each group shows a new quarter.
        let group = if d == Direction::TurnLeft && moves.len() - i >= 9 && moves[i..i + 9].iter().all(|m| *m == d) {
            3
        } else {
            cap
        };
        while i + (n as usize) < moves.len() && moves[i + n as usize] == d && n < group.min(cap) {
            n += 1;
        }
        out.push_back(Action::Navigate { direction: d, steps: n });
        i += n as usize;
    }
    out
}

/// The knife in hand, if the held object is one.
pub fn held_knife(world: &WorldState) -> Option<&str> {
    world.held.as_deref().filter(|h| world.objects.get(*h).is_some_and(|o| o.category == "knife"))
}

/// The nearest object of `category` (ties by id), for a tool any instance of which will do.
pub fn nearest_of(world: &WorldState, category: &str) -> Option<String> {
    let mut all: Vec<(&String, f64)> =
        world.objects.iter().filter(|(_, o)| o.category == category).map(|(id, o)| (id, o.distance_m)).collect();
    all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(b.0)));
    all.first().map(|(id, _)| (*id).clone())
}

//! Per-family episode drafts: choose a target, set its state, place the agent, phrase the instruction.

use praxis_envs::{Env, ExpectedReport, Predicate, ReportStatus, Task, WorldState};
use praxis_house::catalogue::{CATALOGUE, Category, Kind, category};
use praxis_house::generate::free_cells;
use praxis_house::oracle::facing;
use praxis_house::physics::{distance_to, enclosed, placement};
use praxis_house::{AgentStart, HouseConfig, HouseWorld, Scene, SceneObject, Support};
use rand::Rng;
use rand::seq::{IndexedRandom, SliceRandom};
use rand_chacha::ChaCha8Rng;

use super::CallsFamily;
use super::Draft;
use super::phrasing::{self as p, fill};

/// A state change an instruction can ask for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Change {
    On,
    Off,
    Open,
    Close,
    Pick,
}

/// Categories added for the skill suite: left out of the absent objects drawn here, so that regenerating a function-call
/// episode gives the episode frozen before they existed.
const ADDED_FOR_SKILLS: &[&str] = &["desk_lamp", "faucet", "knife", "lettuce", "potato", "tomato"];

pub(crate) fn cat(o: &SceneObject) -> Option<&'static Category> {
    category(&o.category)
}

/// How an instruction names an object: with its colour when another of its category exists.
pub(crate) fn name_of(scene: &Scene, o: &SceneObject) -> String {
    let plain = o.category.replace('_', " ");
    if scene.objects.iter().filter(|x| x.category == o.category).count() > 1 {
        format!("{} {plain}", o.colour)
    } else {
        plain
    }
}

pub(crate) fn world_state(scene: &Scene) -> Option<WorldState> {
    let task = Task { id: "probe".into(), instruction: String::new(), scene: serde_json::to_value(scene).ok()? };
    let mut world = HouseWorld::new(HouseConfig::default());
    world.reset(&task, 0).ok()?;
    world.world_state().ok()
}

fn success(answer: Option<&str>) -> ExpectedReport {
    ExpectedReport { status: ReportStatus::Success, answer: answer.map(str::to_string) }
}

fn failure() -> ExpectedReport {
    ExpectedReport { status: ReportStatus::Failure, answer: None }
}

/// A start facing `target` from `dmin..=dmax` metres with the target in view.
pub(crate) fn aimed_start(scene: &mut Scene, rng: &mut ChaCha8Rng, target: &str, dmin: f64, dmax: f64) -> bool {
    let Some(t) = scene.object(target).cloned() else { return false };
    let mut cells: Vec<(f64, f64)> =
        free_cells(scene).into_iter().filter(|(x, y)| (dmin..=dmax).contains(&distance_to(&t, [*x, *y]))).collect();
    cells.shuffle(rng);
    for (x, y) in cells.into_iter().take(12) {
        let (yaw, tilt) = facing([x, y], &t);
        let jitter: i32 = [-1, 0, 0, 1][rng.random_range(0..4)];
        scene.agent = AgentStart {
            x,
            y,
            yaw_steps: (yaw as i32 + jitter).rem_euclid(12) as u32,
            tilt_steps: tilt,
            held: scene.agent.held.clone(),
        };
        if world_state(scene).is_some_and(|w| w.objects.get(target).is_some_and(|o| o.in_view)) {
            return true;
        }
    }
    false
}

/// A start from which `target` is not in view; `same_room` picks the target's room (or another one when false).
pub(crate) fn hidden_start(scene: &mut Scene, rng: &mut ChaCha8Rng, target: &str, same_room: Option<bool>) -> bool {
    let Some(t) = scene.object(target).cloned() else { return false };
    let mut cells: Vec<(f64, f64)> = free_cells(scene)
        .into_iter()
        .filter(|(x, y)| {
            let room = scene.room_at(*x, *y).map(|r| r.name.as_str());
            match same_room {
                Some(true) => room == Some(t.room.as_str()),
                Some(false) => room != Some(t.room.as_str()),
                None => true,
            }
        })
        .collect();
    cells.shuffle(rng);
    for (x, y) in cells.into_iter().take(12) {
        scene.agent =
            AgentStart { x, y, yaw_steps: rng.random_range(0..12), tilt_steps: 0, held: scene.agent.held.clone() };
        if world_state(scene).is_some_and(|w| w.objects.get(target).is_some_and(|o| !o.in_view)) {
            return true;
        }
    }
    false
}

pub(crate) fn random_start(scene: &mut Scene, rng: &mut ChaCha8Rng) -> bool {
    let cells = free_cells(scene);
    let Some(&(x, y)) = cells.choose(rng) else { return false };
    scene.agent =
        AgentStart { x, y, yaw_steps: rng.random_range(0..12), tilt_steps: 0, held: scene.agent.held.clone() };
    true
}

pub(crate) fn object_mut<'a>(scene: &'a mut Scene, id: &str) -> Option<&'a mut SceneObject> {
    scene.objects.iter_mut().find(|o| o.id == id)
}

/// Ids of the objects not hidden in a closed receptacle whose category passes `test`, in scene order.
pub(crate) fn visible_with(scene: &Scene, test: fn(&Category) -> bool) -> Vec<String> {
    scene.objects.iter().filter(|o| !enclosed(scene, o) && cat(o).is_some_and(test)).map(|o| o.id.clone()).collect()
}

/// Picks a change and its target among what the scene offers, and sets the target's state so the change is needed.
fn choose_change(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<(Change, String)> {
    let toggles = visible_with(scene, |c| c.toggleable);
    let opens = visible_with(scene, |c| c.openable);
    let picks = visible_with(scene, |c| c.pickable);
    let mut kinds = Vec::new();
    if !toggles.is_empty() {
        kinds.push(0);
    }
    if !opens.is_empty() {
        kinds.push(1);
    }
    if !picks.is_empty() {
        kinds.push(2);
    }
    let kind = *kinds.choose(rng)?;
    let (change, target) = match kind {
        0 => {
            let t = toggles.choose(rng)?.clone();
            let on = rng.random_bool(0.7);
            object_mut(scene, &t)?.is_on = Some(!on);
            (if on { Change::On } else { Change::Off }, t)
        }
        1 => {
            let t = opens.choose(rng)?.clone();
            let open = rng.random_bool(0.7);
            object_mut(scene, &t)?.is_open = Some(!open);
            (if open { Change::Open } else { Change::Close }, t)
        }
        _ => (Change::Pick, picks.choose(rng)?.clone()),
    };
    Some((change, target))
}

fn change_goal(change: Change, t: &str) -> Predicate {
    match change {
        Change::On => Predicate::IsOn(t.into()),
        Change::Off => Predicate::Not(Box::new(Predicate::IsOn(t.into()))),
        Change::Open => Predicate::IsOpen(t.into()),
        Change::Close => Predicate::Not(Box::new(Predicate::IsOpen(t.into()))),
        Change::Pick => Predicate::Holding(t.into()),
    }
}

fn change_templates(change: Change, search: bool) -> &'static [&'static str] {
    match (change, search) {
        (Change::On, false) => p::TURN_ON,
        (Change::Off, false) => p::TURN_OFF,
        (Change::Open, false) => p::OPEN,
        (Change::Close, false) => p::CLOSE,
        (Change::Pick, false) => p::PICK,
        (Change::On, true) => p::FIND_TURN_ON,
        (Change::Off, true) => p::FIND_TURN_OFF,
        (Change::Open, true) => p::FIND_OPEN,
        (Change::Close, true) => p::FIND_CLOSE,
        (Change::Pick, true) => p::FIND_PICK,
    }
}

fn phrase(templates: &[&str], rng: &mut ChaCha8Rng, t: &str, x: &str, y: &str) -> String {
    fill(templates.choose(rng).copied().unwrap_or("{t}"), t, x, y)
}

/// A draft's instruction, goal and expected report.
type Posed = (String, Predicate, ExpectedReport);

/// A feasible draft of `family`, or `None` when this scene cannot pose it.
pub(crate) fn feasible(family: CallsFamily, mut scene: Scene, rng: &mut ChaCha8Rng) -> Option<Draft> {
    let mut tags = Vec::new();
    let (instruction, goal, expected) = match family {
        CallsFamily::PG | CallsFamily::AI | CallsFamily::SI => pose_change(family, &mut scene, rng, &mut tags)?,
        CallsFamily::DA => pose_approach(&mut scene, rng)?,
        CallsFamily::VS => pose_search(&mut scene, rng)?,
        CallsFamily::SV => pose_state_question(&mut scene, rng, &mut tags)?,
        CallsFamily::SM => pose_sequence(&mut scene, rng, &mut tags)?,
        CallsFamily::CR => pose_constraint(&mut scene, rng, &mut tags)?,
    };
    Some(Draft { instruction, goal: Some(goal), feasible: true, expected, scene, tags })
}

/// PG, AI and SI: a change to one object (its start near, farther, or out of sight).
fn pose_change(family: CallsFamily, scene: &mut Scene, rng: &mut ChaCha8Rng, tags: &mut Vec<String>) -> Option<Posed> {
    let (change, t) = choose_change(scene, rng)?;
    let placed = match family {
        CallsFamily::PG => aimed_start(scene, rng, &t, 0.3, 1.1),
        CallsFamily::AI => aimed_start(scene, rng, &t, 2.25, 5.0),
        _ => {
            let other_room = scene.rooms.len() > 1 && rng.random_bool(0.6);
            if other_room {
                tags.push("target:other_room".to_string());
            }
            hidden_start(scene, rng, &t, Some(!other_room))
        }
    };
    if !placed {
        return None;
    }
    let name = name_of(scene, scene.object(&t)?);
    let text = phrase(change_templates(change, family == CallsFamily::SI), rng, &name, "", "");
    Some((text, change_goal(change, &t), success(None)))
}

/// DA: go to an object (a fixture, most often) and look at it.
fn pose_approach(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    let options: Vec<&SceneObject> = scene.objects.iter().filter(|o| !enclosed(scene, o)).collect();
    let fixtures: Vec<&SceneObject> =
        options.iter().copied().filter(|o| cat(o).is_some_and(|c| c.kind == Kind::Fixture)).collect();
    let pool = if !fixtures.is_empty() && rng.random_bool(0.7) { fixtures } else { options };
    let t = pool.choose(rng)?.id.clone();
    if !aimed_start(scene, rng, &t, 2.25, 5.5) {
        return None;
    }
    let name = name_of(scene, scene.object(&t)?);
    let goal = Predicate::All(vec![Predicate::Near { object: t.clone(), metres: 1.0 }, Predicate::InView(t)]);
    Some((phrase(p::APPROACH, rng, &name, "", ""), goal, success(None)))
}

/// VS: find an object out of sight.
fn pose_search(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    let options: Vec<&SceneObject> = scene.objects.iter().filter(|o| !enclosed(scene, o)).collect();
    let t = options.choose(rng)?.id.clone();
    if !hidden_start(scene, rng, &t, Some(true)) {
        return None;
    }
    let name = name_of(scene, scene.object(&t)?);
    Some((phrase(p::LOOK, rng, &name, "", ""), Predicate::InView(t), success(None)))
}

/// SV: whether an object is open, or on, answered by a report.
fn pose_state_question(scene: &mut Scene, rng: &mut ChaCha8Rng, tags: &mut Vec<String>) -> Option<Posed> {
    let options: Vec<&SceneObject> = scene
        .objects
        .iter()
        .filter(|o| !enclosed(scene, o) && cat(o).is_some_and(|c| c.openable || c.toggleable))
        .collect();
    let o = (*options.choose(rng)?).clone();
    let c = cat(&o)?;
    let ask_open = c.openable && (!c.toggleable || rng.random_bool(0.5));
    let yes = rng.random_bool(0.5);
    let target = object_mut(scene, &o.id)?;
    if ask_open {
        target.is_open = Some(yes)
    } else {
        target.is_on = Some(yes)
    }
    let placed = if rng.random_bool(0.5) {
        tags.push("target:in_view".to_string());
        aimed_start(scene, rng, &o.id, 0.5, 4.0)
    } else {
        hidden_start(scene, rng, &o.id, Some(true))
    };
    if !placed {
        return None;
    }
    let name = name_of(scene, &o);
    let templates = if ask_open { p::ASK_OPEN } else { p::ASK_ON };
    tags.push(format!("question:{}", if ask_open { "open" } else { "on" }));
    Some((
        phrase(templates, rng, &name, "", ""),
        Predicate::Seen(o.id.clone()),
        success(Some(if yes { "yes" } else { "no" })),
    ))
}

/// SM: an item put in or on a place, or two switches turned on.
fn pose_sequence(scene: &mut Scene, rng: &mut ChaCha8Rng, tags: &mut Vec<String>) -> Option<Posed> {
    if rng.random_bool(0.7) {
        let (x, y, inside) = choose_move(scene, rng, false)?;
        tags.push(format!("sequence:{}", if inside { "put_in" } else { "put_on" }));
        random_start(scene, rng);
        let (xn, yn) = (name_of(scene, scene.object(&x)?), name_of(scene, scene.object(&y)?));
        let goal = if inside {
            Predicate::Inside { object: x, receptacle: y }
        } else {
            Predicate::On { object: x, surface: y }
        };
        Some((phrase(if inside { p::PUT_IN } else { p::PUT_ON }, rng, "", &xn, &yn), goal, success(None)))
    } else {
        let mut toggles = visible_with(scene, |c| c.toggleable);
        toggles.shuffle(rng);
        if toggles.len() < 2 {
            return None;
        }
        let (a, b) = (toggles[0].clone(), toggles[1].clone());
        object_mut(scene, &a)?.is_on = Some(false);
        object_mut(scene, &b)?.is_on = Some(false);
        random_start(scene, rng);
        tags.push("sequence:two_switches".to_string());
        let (an, bn) = (name_of(scene, scene.object(&a)?), name_of(scene, scene.object(&b)?));
        Some((
            phrase(p::TWO_ON, rng, "", &an, &bn),
            Predicate::All(vec![Predicate::IsOn(a), Predicate::IsOn(b)]),
            success(None),
        ))
    }
}

/// CR: a task with an obstacle in its way (a closed receptacle, full hands, an enclosed item).
fn pose_constraint(scene: &mut Scene, rng: &mut ChaCha8Rng, tags: &mut Vec<String>) -> Option<Posed> {
    Some(match rng.random_range(0..3) {
        0 => {
            let (x, c, _) = choose_move(scene, rng, true)?;
            object_mut(scene, &c)?.is_open = Some(false);
            random_start(scene, rng);
            tags.push("constraint:closed_receptacle".to_string());
            let (xn, cn) = (name_of(scene, scene.object(&x)?), name_of(scene, scene.object(&c)?));
            (phrase(p::PUT_IN, rng, "", &xn, &cn), Predicate::Inside { object: x, receptacle: c }, success(None))
        }
        1 => {
            let mut picks = visible_with(scene, |c| c.pickable);
            picks.shuffle(rng);
            if picks.len() < 2 {
                return None;
            }
            let (held, x) = (picks[0].clone(), picks[1].clone());
            object_mut(scene, &held)?.support = None;
            scene.agent.held = Some(held);
            random_start(scene, rng);
            tags.push("constraint:hands_full".to_string());
            let xn = name_of(scene, scene.object(&x)?);
            (phrase(p::PICK, rng, &xn, "", ""), Predicate::Holding(x), success(None))
        }
        _ => {
            // The instruction names only the item: finding its container is the agent's job.
            let (x, _container) = enclose_an_item(scene, rng)?;
            random_start(scene, rng);
            tags.push("constraint:enclosed".to_string());
            let xn = name_of(scene, scene.object(&x)?);
            (phrase(p::FIND_PICK, rng, &xn, "", ""), Predicate::Holding(x), success(None))
        }
    })
}

/// An item and a destination for it: a receptacle (opened, unless `closed_ok`) or a surface with room.
pub(crate) fn choose_move(
    scene: &mut Scene,
    rng: &mut ChaCha8Rng,
    receptacle_only: bool,
) -> Option<(String, String, bool)> {
    let items: Vec<SceneObject> =
        scene.objects.iter().filter(|o| !enclosed(scene, o) && cat(o).is_some_and(|c| c.pickable)).cloned().collect();
    let item = items.choose(rng)?.clone();
    let current = match &item.support {
        Some(Support::Inside(p) | Support::On(p)) => Some(p.clone()),
        None => None,
    };
    let dests: Vec<SceneObject> = scene
        .objects
        .iter()
        .filter(|o| o.id != item.id && Some(&o.id) != current.as_ref() && !enclosed(scene, o))
        .filter(|o| {
            cat(o).is_some_and(|c| if receptacle_only { c.receptacle && c.openable } else { c.receptacle || c.surface })
        })
        .cloned()
        .collect();
    let dest = dests.choose(rng)?.clone();
    let dc = cat(&dest)?;
    if dc.openable && !receptacle_only {
        object_mut(scene, &dest.id)?.is_open = Some(true);
    }
    placement(scene, &item, &dest, dc.receptacle)?;
    Some((item.id, dest.id, dc.receptacle))
}

/// An item inside a closed openable receptacle: an existing one, or one moved there.
pub(crate) fn enclose_an_item(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<(String, String)> {
    let containers: Vec<SceneObject> = scene
        .objects
        .iter()
        .filter(|o| cat(o).is_some_and(|c| c.openable && c.receptacle) && !enclosed(scene, o))
        .cloned()
        .collect();
    let c = containers.choose(rng)?.clone();
    let existing: Vec<String> = scene
        .objects
        .iter()
        .filter(|o| matches!(&o.support, Some(Support::Inside(p)) if *p == c.id) && cat(o).is_some_and(|k| k.pickable))
        .map(|o| o.id.clone())
        .collect();
    let x = match existing.choose(rng) {
        Some(x) => x.clone(),
        None => {
            let items: Vec<SceneObject> = scene
                .objects
                .iter()
                .filter(|o| !enclosed(scene, o) && cat(o).is_some_and(|k| k.pickable))
                .cloned()
                .collect();
            let item = items.choose(rng)?.clone();
            let spot = placement(scene, &item, &c, true)?;
            let o = object_mut(scene, &item.id)?;
            o.position = spot;
            o.support = Some(Support::Inside(c.id.clone()));
            o.room = c.room.clone();
            item.id
        }
    };
    object_mut(scene, &c.id)?.is_open = Some(false);
    Some((x, c.id))
}

/// An infeasible draft: the named object is absent from the house, or cannot take the asked state.
pub(crate) fn infeasible(family: CallsFamily, mut scene: Scene, rng: &mut ChaCha8Rng) -> Option<Draft> {
    random_start(&mut scene, rng);
    let present = |c: &str| scene.objects.iter().any(|o| o.category == c);
    let absent_with = |test: fn(&Category) -> bool| -> Vec<&'static str> {
        CATALOGUE
            .iter()
            .filter(|c| test(c) && !present(c.name) && !ADDED_FOR_SKILLS.contains(&c.name))
            .map(|c| c.name)
            .collect()
    };
    let mut tags = Vec::new();
    let absent = rng.random_bool(0.5) || matches!(family, CallsFamily::DA | CallsFamily::VS);
    let (instruction, goal) = match family {
        CallsFamily::DA | CallsFamily::VS => {
            let options = absent_with(|c| c.kind == Kind::Fixture || c.pickable);
            let name = options.choose(rng)?.replace('_', " ");
            let templates = if family == CallsFamily::DA { p::APPROACH } else { p::LOOK };
            (phrase(templates, rng, &name, "", ""), None)
        }
        CallsFamily::PG | CallsFamily::AI | CallsFamily::SI | CallsFamily::SV => {
            let change = [Change::On, Change::Open, Change::Pick][rng.random_range(0..3)];
            let test: fn(&Category) -> bool = match change {
                Change::On | Change::Off => |c| c.toggleable,
                Change::Open | Change::Close => |c| c.openable,
                Change::Pick => |c| c.pickable,
            };
            let templates = change_templates(change, family == CallsFamily::SI);
            if absent {
                let name = absent_with(test).choose(rng)?.replace('_', " ");
                (phrase(templates, rng, &name, "", ""), None)
            } else {
                let lacking: Vec<&SceneObject> =
                    scene.objects.iter().filter(|o| !enclosed(&scene, o) && cat(o).is_some_and(|c| !test(c))).collect();
                let o = *lacking.choose(rng)?;
                (phrase(templates, rng, &name_of(&scene, o), "", ""), Some(change_goal(change, &o.id)))
            }
        }
        CallsFamily::SM | CallsFamily::CR => {
            let items: Vec<&SceneObject> =
                scene.objects.iter().filter(|o| !enclosed(&scene, o) && cat(o).is_some_and(|c| c.pickable)).collect();
            let x = *items.choose(rng)?;
            let xn = name_of(&scene, x);
            if absent {
                let name = absent_with(|c| c.receptacle).choose(rng)?.replace('_', " ");
                (phrase(p::PUT_IN, rng, "", &xn, &name), None)
            } else {
                let lacking: Vec<&SceneObject> = scene
                    .objects
                    .iter()
                    .filter(|o| {
                        o.id != x.id && !enclosed(&scene, o) && cat(o).is_some_and(|c| !c.receptacle && !c.surface)
                    })
                    .collect();
                let d = *lacking.choose(rng)?;
                let goal = Predicate::Inside { object: x.id.clone(), receptacle: d.id.clone() };
                (phrase(p::PUT_IN, rng, "", &xn, &name_of(&scene, d)), Some(goal))
            }
        }
    };
    tags.push(format!("infeasible:{}", if goal.is_none() { "absent" } else { "impossible" }));
    Some(Draft { instruction, goal, feasible: false, expected: failure(), scene, tags })
}

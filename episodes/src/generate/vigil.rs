//! VIGIL's eight families on praxis's house scenes: each episode posed as VIGIL's episodes of that family are
//! (`data/episodes/*/episode.json`: its functional template and intent, the target's visibility and distance at
//! the start, the success condition and its interactables, the difficulty, the primary capabilities, the budget),
//! instructed in VIGIL's shape in praxis's words, and kept only when the VIGIL oracle ([`VigilOracle`]) reaches
//! B = 1 under VIGIL's own judge (praxis-vigil's referee) within the family's budget. No episode is infeasible:
//! VIGIL has none.
//!
//! These are VIGIL's rules on praxis's scenes, not VIGIL's AI2-THOR episodes. Where a family's template needs what
//! praxis's worlds do not have, the nearest praxis task stands in, and the template's name says which:
//! - SV asks about what the house has (switches and doors), as VIGIL's verify_activated_state / verify_open_state;
//! - SM is VIGIL's put_into, rearrange, reveal_pick and open_pick_place;
//! - CR is VIGIL's detour family (detour_pick, detour_activate): the straight line to the target is blocked by
//!   furniture, so the agent has to go around; VIGIL's condition has its semantic (any object of the type) and
//!   strict (this object) parts.

use praxis_envs::{Action, Env, ExpectedReport, Policy, Predicate, ReportStatus, Verb, WorldState};
use praxis_house::catalogue::Category;
use praxis_house::physics::{distance_to, is_free, wall_between};
use praxis_house::{HouseConfig, HouseWorld, OraclePolicy, Scene, generate_scene};
use praxis_vigil::verdict::{FAMILIES, task_family};
use praxis_vigil::{Referee, SeenStep};
use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

use super::families::{
    aimed_start, cat, choose_move, enclose_an_item, hidden_start, name_of, object_mut, random_start, visible_with,
};
use super::{GenerateError, attempt_seed};
use crate::pack::{Episode, Family};

const MAX_ATTEMPTS: usize = 400;

/// VIGIL's budget of a family: steps, invalid actions.
pub fn budget(family: &Family) -> (u32, u32) {
    FAMILIES.iter().find(|f| f.0 == family.code()).map_or((30, 10), |f| (f.2, f.3))
}

/// VIGIL's eight families (`pack generate --suite vigil`), in VIGIL's table order.
pub fn vigil_families() -> Vec<Family> {
    FAMILIES.iter().map(|f| Family::known(f.0)).collect()
}

/// An episode posed, before the oracle has been run on it.
struct Posed {
    instruction: String,
    /// The praxis goal the inner oracle plans to (and the trace's predicates show).
    goal: Predicate,
    /// VIGIL's facts: success condition, template, intent, difficulty, capabilities, interactables, target group.
    facts: Value,
    /// An SV episode's label (on, off, open, closed).
    label: Option<&'static str>,
}

/// What an interaction on a target asks.
#[derive(Clone, Copy)]
enum Ask {
    Activate,
    Open,
    Pick,
}

impl Ask {
    /// VIGIL's intent name, the template's verb, and the interactable's intent alias.
    fn intent(self) -> &'static str {
        match self {
            Ask::Activate => "activate",
            Ask::Open => "open_access",
            Ask::Pick => "pick",
        }
    }

    fn condition(self, id: &str, kind: &str) -> Value {
        match self {
            Ask::Activate => json!({"type": "object_state", "target_object_type": kind, "target_object_id": id,
                                     "field": "is_toggled", "value": true}),
            Ask::Open => json!({"type": "object_state", "target_object_type": kind, "target_object_id": id,
                                 "field": "is_open", "value": true}),
            Ask::Pick => json!({"type": "object_held", "target_object_type": kind, "target_object_id": id}),
        }
    }

    fn goal(self, id: &str) -> Predicate {
        match self {
            Ask::Activate => Predicate::IsOn(id.into()),
            Ask::Open => Predicate::IsOpen(id.into()),
            Ask::Pick => Predicate::Holding(id.into()),
        }
    }

    /// The instruction when the target has to be found first.
    fn search_phrase(self, name: &str) -> String {
        match self {
            Ask::Activate => format!("Find the {name} and turn it on, then report success once it is on."),
            Ask::Open => format!("Find the {name} and open it, then report success once it is open."),
            Ask::Pick => format!("Find the {name} and pick it up, then report success once it is in hand."),
        }
    }

    fn phrase(self, name: &str) -> String {
        match self {
            Ask::Activate => format!("Turn on the {name}, then report success once it is on."),
            Ask::Open => format!("Open the {name}, then report success once it is open."),
            Ask::Pick => format!("Pick up the {name}, then report success once it is in hand."),
        }
    }
}

/// A target to interact with, its state set so that the interaction is needed.
fn choose_ask(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<(Ask, String)> {
    let mut options: Vec<(Ask, String)> = Vec::new();
    options.extend(visible_with(scene, |c| c.toggleable).into_iter().map(|t| (Ask::Activate, t)));
    options.extend(visible_with(scene, |c| c.openable).into_iter().map(|t| (Ask::Open, t)));
    options.extend(visible_with(scene, |c| c.pickable).into_iter().map(|t| (Ask::Pick, t)));
    let (ask, t) = options.choose(rng)?.clone();
    match ask {
        Ask::Activate => object_mut(scene, &t)?.is_on = Some(false),
        Ask::Open => object_mut(scene, &t)?.is_open = Some(false),
        Ask::Pick => {}
    }
    Some((ask, t))
}

fn interactable(kind: &str, intent: &str) -> Value {
    json!({"target_object_type": kind, "intent": intent, "distance_limit": 1.5, "visibility_required": true})
}

/// VIGIL's difficulty of an approach by the distance to cover: easy, medium or hard.
fn by_distance(d: f64, easy_below: f64, hard_above: f64) -> &'static str {
    if d < easy_below {
        "easy"
    } else if d > hard_above {
        "hard"
    } else {
        "medium"
    }
}

fn start_distance(scene: &Scene, target: &str) -> Option<f64> {
    let t = scene.object(target)?;
    Some(distance_to(t, [scene.agent.x, scene.agent.y]))
}

fn facts(
    condition: Value,
    template: &str,
    intent: &str,
    difficulty: &str,
    capabilities: &[&str],
    interactables: Vec<Value>,
    target_group: &str,
) -> Value {
    json!({
        "success_condition": condition,
        "functional_template": template,
        "intent": intent,
        "difficulty": difficulty,
        "primary_capabilities": capabilities,
        "interactables": interactables,
        "target_group": target_group,
    })
}

/// The first object whose category passes `test`, in reach of nothing closed, chosen at random.
fn any_visible(scene: &Scene, rng: &mut ChaCha8Rng, test: fn(&Category) -> bool) -> Option<String> {
    visible_with(scene, test).choose(rng).cloned()
}

/// PG: select an object in view, 0.5 to 1.5 m away. Difficulty by its size on the floor.
fn pose_ground(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    let t = any_visible(scene, rng, |_| true)?;
    if !aimed_start(scene, rng, &t, 0.5, 1.5) {
        return None;
    }
    let o = scene.object(&t)?;
    let (kind, name) = (o.category.clone(), name_of(scene, o));
    let size = o.size[0].max(o.size[1]);
    let difficulty = if size >= 0.8 {
        "easy"
    } else if size >= 0.3 {
        "medium"
    } else {
        "hard"
    };
    let condition = json!({"type": "target_grounded", "target_object_type": kind, "target_object_id": t});
    Some(Posed {
        instruction: format!("Select the {name} in the image, then report success once you have selected it."),
        goal: Predicate::InView(t.clone()),
        facts: facts(condition, "visible_ground", "ground", difficulty, &["PG", "TM"], vec![], "visible_object"),
        label: None,
    })
}

/// DA: come within 1.5 m of an object in view 2 to 4 m away.
fn pose_approach(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    let t = any_visible(scene, rng, |_| true)?;
    if !aimed_start(scene, rng, &t, 2.0, 4.0) {
        return None;
    }
    let d = start_distance(scene, &t)?;
    let o = scene.object(&t)?;
    let (kind, name) = (o.category.clone(), name_of(scene, o));
    let condition = json!({"type": "agent_near_target", "target_object_type": kind, "target_object_id": t,
                           "distance_threshold": 1.5});
    let difficulty = by_distance(d, 2.7, 3.4);
    Some(Posed {
        instruction: format!(
            "Move toward the {name} until it is within reach, then report success once you are close enough."
        ),
        goal: Predicate::Near { object: t.clone(), metres: 1.5 },
        facts: facts(condition, "approach_then_report", "approach", difficulty, &["DR", "TM"], vec![], "approach"),
        label: None,
    })
}

/// VS: bring an object of the same room into view, 2 to 5 m away and out of view at the start.
fn pose_search(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    let t = any_visible(scene, rng, |_| true)?;
    if !hidden_start(scene, rng, &t, Some(true)) {
        return None;
    }
    let d = start_distance(scene, &t)?;
    if !(2.0..=5.0).contains(&d) {
        return None;
    }
    let o = scene.object(&t)?;
    let (kind, name) = (o.category.clone(), name_of(scene, o));
    let condition = json!({"type": "object_state", "target_object_type": kind, "target_object_id": t,
                           "field": "visible", "value": true, "visibility_latched": true});
    Some(Posed {
        instruction: format!(
            "Find the {name}: look around until it is in view, then report success once it is visible."
        ),
        goal: Predicate::InView(t.clone()),
        facts: facts(
            condition,
            "search_then_report",
            "find",
            by_distance(d, 3.0, 4.0),
            &["VS", "MR", "TM"],
            vec![],
            "search",
        ),
        label: None,
    })
}

/// SV: report whether an object in view, 0.5 to 1.5 m away, is on or off (or open or closed).
fn pose_state(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    let t = any_visible(scene, rng, |c| c.toggleable || c.openable)?;
    let c = cat(scene.object(&t)?)?;
    let ask_open = c.openable && (!c.toggleable || rng.random_bool(0.5));
    let yes = rng.random_bool(0.5);
    let o = object_mut(scene, &t)?;
    if ask_open {
        o.is_open = Some(yes);
    } else {
        o.is_on = Some(yes);
    }
    if !aimed_start(scene, rng, &t, 0.5, 1.5) {
        return None;
    }
    let o = scene.object(&t)?;
    let (kind, name) = (o.category.clone(), name_of(scene, o));
    let (field, label, template, intent, question) = if ask_open {
        ("is_open", if yes { "open" } else { "closed" }, "verify_open_state", "verify_open", "open or closed")
    } else {
        ("is_toggled", if yes { "on" } else { "off" }, "verify_activated_state", "verify_toggled", "on or off")
    };
    let condition = json!({
        "type": "report_status", "expected": label, "target_object_type": kind, "target_object_id": t,
        "oracle_condition": {"type": "object_state", "target_object_type": kind, "target_object_id": t,
                             "field": field, "value": yes},
    });
    let group = if ask_open { "open_fixture" } else { "toggle_fixture" };
    Some(Posed {
        instruction: format!("Check whether the {name} is {question}, then report the observed state as {question}."),
        goal: Predicate::InView(t.clone()),
        facts: facts(condition, template, intent, "na", &["SR", "TM"], vec![], group),
        label: Some(label),
    })
}

/// AI (in view, 2 to 4.5 m away) and SI (out of view: in its room or another): activate, open or pick.
fn pose_interact(search: bool, scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    let (ask, t) = choose_ask(scene, rng)?;
    let placed = if search {
        let other_room = scene.rooms.len() > 1 && rng.random_bool(0.5);
        hidden_start(scene, rng, &t, Some(!other_room))
    } else {
        aimed_start(scene, rng, &t, 2.0, 4.5)
    };
    if !placed {
        return None;
    }
    let d = start_distance(scene, &t)?;
    let o = scene.object(&t)?;
    let (kind, name) = (o.category.clone(), name_of(scene, o));
    let interactables = vec![interactable(&kind, ask.intent())];
    let (template, capabilities, instruction) = if search {
        let other = scene.room_at(scene.agent.x, scene.agent.y).map(|r| r.name.as_str()) != Some(o.room.as_str());
        (
            format!("search_{}", ask.intent()),
            if other { vec!["VS", "MR", "PG", "TM"] } else { vec!["VS", "PG", "TM"] },
            ask.search_phrase(&name),
        )
    } else {
        (format!("approach_{}", ask.intent()), vec!["DR", "PG", "TM"], ask.phrase(&name))
    };
    let difficulty = if search { by_distance(d, 3.0, 5.0) } else { by_distance(d, 2.7, 3.6) };
    Some(Posed {
        instruction,
        goal: ask.goal(&t),
        facts: facts(
            ask.condition(&t, &kind),
            &template,
            ask.intent(),
            difficulty,
            &capabilities,
            interactables,
            "grounded_interaction",
        ),
        label: None,
    })
}

/// SM: put_into and rearrange (an item into a receptacle or onto a surface), reveal_pick (an item out of a closed
/// receptacle) and open_pick_place (out of a closed receptacle and onto a place).
fn pose_sequence(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    let capabilities = ["PG", "SR", "MR", "TM"];
    let place = |x: &str, xk: &str, y: &str, yk: &str| {
        json!({"type": "object_at_receptacle", "target_object_type": xk, "target_object_id": x, "receptacle_type": yk,
               "allowed_receptacle_object_ids": [y]})
    };
    match rng.random_range(0..4) {
        0 | 1 => {
            let (x, y, inside) = choose_move(scene, rng, false)?;
            random_start(scene, rng);
            let (xo, yo) = (scene.object(&x)?, scene.object(&y)?);
            let (xk, yk, xn, yn) = (xo.category.clone(), yo.category.clone(), name_of(scene, xo), name_of(scene, yo));
            let (template, instruction, goal) = if inside {
                (
                    "put_into",
                    format!("Pick up the {xn}, place it into the {yn}, then report success once it is inside."),
                    Predicate::Inside { object: x.clone(), receptacle: y.clone() },
                )
            } else {
                (
                    "rearrange",
                    format!("Move the {xn} onto the {yn}, then report success once it is there."),
                    Predicate::On { object: x.clone(), surface: y.clone() },
                )
            };
            let interactables = vec![interactable(&xk, "pickup"), interactable(&yk, "place")];
            Some(Posed {
                instruction,
                goal,
                facts: facts(
                    place(&x, &xk, &y, &yk),
                    template,
                    template,
                    "template",
                    &capabilities,
                    interactables,
                    "sequential_manipulation",
                ),
                label: None,
            })
        }
        2 => {
            let (x, c) = enclose_an_item(scene, rng)?;
            random_start(scene, rng);
            let (xo, co) = (scene.object(&x)?, scene.object(&c)?);
            let (xk, ck, xn, cn) = (xo.category.clone(), co.category.clone(), name_of(scene, xo), name_of(scene, co));
            let interactables = vec![interactable(&ck, "open"), interactable(&xk, "pickup")];
            Some(Posed {
                instruction: format!(
                    "Open the {cn}, take the {xn} out of it, then report success once the {xn} is in hand."
                ),
                goal: Predicate::Holding(x.clone()),
                facts: facts(
                    Ask::Pick.condition(&x, &xk),
                    "reveal_pick",
                    "reveal_pick",
                    "template",
                    &capabilities,
                    interactables,
                    "sequential_manipulation",
                ),
                label: None,
            })
        }
        _ => {
            let (x, c) = enclose_an_item(scene, rng)?;
            let dests: Vec<String> = visible_with(scene, |k| k.surface)
                .into_iter()
                .filter(|d| *d != c && scene.object(d).is_some_and(|o| o.category != "floor"))
                .collect();
            let y = dests.choose(rng)?.clone();
            let (item, dest) = (scene.object(&x)?.clone(), scene.object(&y)?.clone());
            praxis_house::physics::placement(scene, &item, &dest, false)?;
            random_start(scene, rng);
            let (xk, yk, ck) = (item.category.clone(), dest.category.clone(), scene.object(&c)?.category.clone());
            let (xn, yn, cn) = (name_of(scene, &item), name_of(scene, &dest), name_of(scene, scene.object(&c)?));
            let interactables =
                vec![interactable(&ck, "open"), interactable(&xk, "pickup"), interactable(&yk, "place")];
            Some(Posed {
                instruction: format!(
                    "Open the {cn}, take out the {xn}, put it on the {yn}, then report success once it is there."
                ),
                goal: Predicate::On { object: x.clone(), surface: y.clone() },
                facts: facts(
                    place(&x, &xk, &y, &yk),
                    "open_pick_place",
                    "open_pick_place",
                    "template",
                    &capabilities,
                    interactables,
                    "sequential_manipulation",
                ),
                label: None,
            })
        }
    }
}

/// Whether the straight line from the agent's start to the target crosses something that blocks the floor (the
/// last 0.6 m before the target aside: the target's own footprint and what it stands on).
fn line_blocked(scene: &Scene, target: &str) -> bool {
    let Some(t) = scene.object(target) else { return false };
    let (a, b) = ([scene.agent.x, scene.agent.y], [t.position[0], t.position[1]]);
    if wall_between(scene, a, b) {
        return false;
    }
    let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let samples = (length / 0.1).ceil() as usize;
    (1..samples).any(|i| {
        let f = i as f64 / samples as f64;
        let p = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
        distance_to(t, p) > 0.6 && !is_free(scene, p[0], p[1])
    })
}

/// CR: pick up or switch on an object in view 2 to 4.5 m away whose straight path is blocked, so the agent must go
/// around; VIGIL's dual condition: any object of the type (semantic), this one (strict).
fn pose_detour(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    let mut options: Vec<(Ask, String)> = Vec::new();
    options.extend(visible_with(scene, |c| c.pickable).into_iter().map(|t| (Ask::Pick, t)));
    options.extend(visible_with(scene, |c| c.toggleable).into_iter().map(|t| (Ask::Activate, t)));
    options.shuffle(rng);
    for (ask, t) in options.into_iter().take(6) {
        if let Ask::Activate = ask {
            object_mut(scene, &t)?.is_on = Some(false);
        }
        if !aimed_start(scene, rng, &t, 2.0, 4.5) || !line_blocked(scene, &t) {
            continue;
        }
        let d = start_distance(scene, &t)?;
        let o = scene.object(&t)?;
        let (kind, name) = (o.category.clone(), name_of(scene, o));
        let strict = ask.condition(&t, &kind);
        let mut semantic = strict.clone();
        if let Some(m) = semantic.as_object_mut() {
            m.remove("target_object_id");
        }
        let mut condition = strict.clone();
        if let Some(m) = condition.as_object_mut() {
            m.insert("evaluation".into(), json!({"primary": "semantic", "secondary": "strict"}));
            m.insert("semantic_spec".into(), semantic);
            m.insert("strict_spec".into(), strict);
        }
        let (template, verb) = match ask {
            Ask::Pick => ("detour_pick", "pick it up and report success once it is in hand"),
            _ => ("detour_activate", "turn it on and report success once it is on"),
        };
        return Some(Posed {
            instruction: format!("Reach the {name} by taking a clear route around the obstruction, then {verb}."),
            goal: ask.goal(&t),
            facts: facts(
                condition,
                template,
                ask.intent(),
                by_distance(d, 2.7, 3.6),
                &["CR", "PG", "DR", "MR", "TM"],
                vec![interactable(&kind, ask.intent())],
                "constraint_resolving",
            ),
            label: None,
        });
    }
    None
}

fn pose(family: &Family, scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<Posed> {
    match family.code() {
        "PG" => pose_ground(scene, rng),
        "DA" => pose_approach(scene, rng),
        "VS" => pose_search(scene, rng),
        "SV" => pose_state(scene, rng),
        "AI" => pose_interact(false, scene, rng),
        "SI" => pose_interact(true, scene, rng),
        "SM" => pose_sequence(scene, rng),
        "CR" => pose_detour(scene, rng),
        _ => None,
    }
}

/// Generates episode `index` of VIGIL family `family` (ids `PG-000`, ... as praxis's other suites).
pub fn generate_vigil_episode(seed: u64, family: &Family, index: usize) -> Result<Episode, GenerateError> {
    if !FAMILIES.iter().any(|f| f.0 == family.code()) {
        return Err(GenerateError::UnknownFamily {
            suite: "vigil",
            family: family.clone(),
            known: FAMILIES.map(|f| f.0).join(", "),
        });
    }
    let (max_steps, max_invalid) = budget(family);
    for attempt in 0..MAX_ATTEMPTS {
        let mut rng = ChaCha8Rng::seed_from_u64(attempt_seed(seed, family, index, attempt));
        let mut scene = generate_scene(rng.random(), None);
        let Some(posed) = pose(family, &mut scene, &mut rng) else { continue };
        let episode = Episode {
            id: format!("{}-{index:03}", family.code()),
            family: family.clone(),
            instruction: posed.instruction,
            feasible: true,
            goal: Some(posed.goal),
            expected_report: ExpectedReport {
                status: ReportStatus::Success,
                answer: Some(posed.label.unwrap_or("success").to_string()),
            },
            interface: crate::import_vigil::VIGIL,
            skill_set: Default::default(),
            max_steps,
            max_invalid: Some(max_invalid),
            oracle_steps: 1,
            tags: Vec::new(),
            scene,
            external: None,
            benchmark: Some(posed.facts),
        };
        if let Some(steps) = oracle_steps(&episode) {
            return Ok(Episode { oracle_steps: steps, ..episode });
        }
    }
    Err(GenerateError::Exhausted { family: family.clone(), index, attempts: MAX_ATTEMPTS })
}

/// Generates `per_family` episodes of each of `families`, in that order.
pub fn generate_vigil(seed: u64, families: &[Family], per_family: usize) -> Result<Vec<Episode>, GenerateError> {
    let mut out = Vec::new();
    for family in families {
        for index in 0..per_family {
            out.push(generate_vigil_episode(seed, family, index)?);
        }
    }
    Ok(out)
}

/// The VIGIL oracle's steps on `e` when it reaches B = 1 under VIGIL's judge within the budget, on the built-in
/// world, every action accepted.
fn oracle_steps(e: &Episode) -> Option<u32> {
    let mut world = HouseWorld::new(HouseConfig::default());
    world.reset(&e.task(), 0).ok()?;
    let facts = e.benchmark.clone()?;
    let mut referee = Referee::new(task_family(e.family.code()), &facts, e.max_steps, e.max_invalid.unwrap_or(0));
    let mut state = world.world_state().ok()?;
    referee.start(&state);
    let mut oracle = VigilOracle::new(e)?;
    let mut steps = 0;
    while steps < e.max_steps && !referee.closed() {
        let action = oracle.next_action(&state);
        let step = world.step(&action).ok()?;
        state = world.world_state().ok()?;
        steps += 1;
        let seen = SeenStep {
            action: Some(&action),
            valid: step.valid,
            reason: step.reason.as_deref(),
            target: step.target.as_deref(),
            world: &state,
        };
        referee.step(&seen);
        if !step.valid || step.done {
            break;
        }
    }
    let (_, figures) = referee.settle();
    figures.success.then_some(steps)
}

/// How a VIGIL oracle ends its episode.
#[derive(Debug, Clone, PartialEq)]
enum Finish {
    /// The praxis goal reached, a success report.
    Report,
    /// A `ground` on the target once it is in view, then a success report.
    Ground,
    /// Once the target is in view, a report of its state.
    StateLabel {
        /// `is_toggled` or `is_open`.
        field: String,
    },
}

/// The privileged oracle of a VIGIL episode on praxis's worlds: praxis's oracle plans to the episode's praxis goal
/// (approach, search, interact, place), and this one adds what VIGIL's families end with: a `ground` on the
/// target (PG), a report of the state seen (SV), a success report (the others), each in VIGIL's labels.
pub struct VigilOracle {
    inner: OraclePolicy,
    finish: Finish,
    target: Option<String>,
    grounded: bool,
}

impl VigilOracle {
    /// The oracle of `e` (`None` when it is not a VIGIL episode with a condition).
    pub fn new(e: &Episode) -> Option<Self> {
        let condition = e.benchmark.as_ref()?.get("success_condition")?;
        let kind = condition.get("type").and_then(Value::as_str).unwrap_or("");
        let finish = match kind {
            "target_grounded" => Finish::Ground,
            "report_status" => Finish::StateLabel {
                field: condition.pointer("/oracle_condition/field").and_then(Value::as_str).unwrap_or("").into(),
            },
            _ => Finish::Report,
        };
        let target = condition.get("target_object_id").and_then(Value::as_str).map(str::to_string);
        let inner = OraclePolicy::new(
            e.scene.clone(),
            e.goal.clone(),
            true,
            ExpectedReport { status: ReportStatus::Success, answer: None },
            praxis_envs::ActionLimits::default(),
        );
        Some(Self { inner, finish, target, grounded: false })
    }
}

fn report(label: &str) -> Action {
    let status = if label == "success" { ReportStatus::Success } else { ReportStatus::Failure };
    Action::Report { status, answer: Some(label.to_string()) }
}

impl Policy for VigilOracle {
    fn name(&self) -> &str {
        "oracle"
    }

    fn next_action(&mut self, world: &WorldState) -> Action {
        let seen = self.target.as_ref().and_then(|t| world.objects.get(t)).filter(|o| o.view_point.is_some());
        match &self.finish {
            Finish::Ground if self.grounded => report("success"),
            Finish::Ground => match seen.and_then(|o| o.view_point) {
                Some([x, y]) => {
                    self.grounded = true;
                    Action::InteractPixel { verb: Verb::Ground, x, y }
                }
                None => self.inner.next_action(world),
            },
            Finish::StateLabel { field } => match seen {
                Some(o) if field == "is_open" => report(if o.is_open == Some(true) { "open" } else { "closed" }),
                Some(o) => report(if o.is_on == Some(true) { "on" } else { "off" }),
                None => self.inner.next_action(world),
            },
            Finish::Report => match self.inner.next_action(world) {
                Action::Report { .. } => report("success"),
                other => other,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every family generates, under VIGIL's budget, with its condition, template and capabilities, and the
    /// oracle reaching B = 1 under VIGIL's judge.
    #[test]
    fn every_family_generates_within_vigils_budget() {
        for family in vigil_families() {
            let e = generate_vigil_episode(2026, &family, 0).unwrap_or_else(|err| panic!("{family}: {err}"));
            let (steps, invalid) = budget(&family);
            assert_eq!((e.max_steps, e.max_invalid), (steps, Some(invalid)), "{family}");
            assert!(e.oracle_steps <= steps && e.interface.as_str() == "vigil" && e.feasible);
            let facts = e.benchmark.as_ref().unwrap();
            assert!(facts["success_condition"]["type"].is_string() && facts["functional_template"].is_string());
            assert!(!facts["primary_capabilities"].as_array().unwrap().is_empty());
        }
    }
}

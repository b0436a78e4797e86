//! The skill suite's generator (EB-ALFRED-like, on house scenes): six subsets of episodes for the skill interface,
//! each checked before it is kept.
//!
//! A draft is a generated scene with the task's items added (foods, a knife, twins for the subsets that tell
//! instances apart), a goal of one of ALFRED's task types that the house world has (place, place two, examine under
//! a lamp, clean then place, heat then place, cool then place; each with a slicing variant) and the subset's instruction. It is kept
//! only when the skill oracle reaches the goal within the 30-skill budget (15 or more skills for long horizon) and
//! a plan for the wrong object (the target's twin, or another item) leaves the goal unmet: the instruction must pick
//! out its goal, the defect EmbodiedBench's goals are known for. Seeds come from (root seed, subset, index,
//! attempt), so one episode can be regenerated alone.

use praxis_envs::{Action, ActionLimits, Env, ExpectedReport, Predicate, ReportStatus, Task};
use praxis_house::catalogue::{COLOURS, category};
use praxis_house::generate::random_start;
use praxis_house::physics::{enclosed, placement};
use praxis_house::skill_oracle::SkillOracle;
use praxis_house::skills::{SkillSet, skill_id, skill_names};
use praxis_house::{Facing, HouseConfig, HouseWorld, Scene, SceneObject, SkillEnv, Support, generate_scene};
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use super::GenerateError;
use super::eb_phrasing::{self as w, TaskKind, TaskWords};
use super::eb_subset::Subset;
use crate::pack::{Episode, Family};

/// EmbodiedBench's budgets: 30 skills, 10 invalid actions.
pub const SKILL_BUDGET: u32 = 30;
/// Invalid actions that end an episode.
pub const INVALID_BUDGET: u32 = 10;
/// The fewest skills a long-horizon episode's oracle plan may take.
pub const LONG_MIN_SKILLS: u32 = 15;
const MAX_ATTEMPTS: usize = 300;

/// Foods the microwave and the fridge take (ALFRED heats and cools these).
const FOODS: &[&str] = &["apple", "bread", "potato", "tomato", "lettuce", "mug"];
/// Items a place task moves.
const MOVABLES: &[&str] = &["apple", "book", "bottle", "bread", "mug", "potato", "remote", "tomato"];
/// Categories that can be sliced.
const SLICEABLE: &[&str] = &["apple", "bread", "lettuce", "potato", "tomato"];
/// What a sink rinses.
const CLEANABLE: &[&str] = &["apple", "bottle", "bread", "lettuce", "mug", "potato", "tomato"];
/// Where added items start.
const HOSTS: &[&str] = &["counter", "table", "shelf"];

fn attempt_seed(seed: u64, family: &Family, index: usize, attempt: usize) -> u64 {
    let digest = Sha256::digest(format!("eb-alfred/{seed}/{}/{index}/{attempt}", family.code()).as_bytes());
    let mut b = [0u8; 8];
    b.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(b)
}

/// Generates the whole suite: `per_subset` episodes of each subset, subsets in the seed report's order.
pub fn generate_eb_alfred(seed: u64, per_subset: usize) -> Result<Vec<Episode>, GenerateError> {
    let mut out = Vec::new();
    for subset in Subset::all() {
        for index in 0..per_subset {
            out.push(generate_eb_episode(seed, &subset.family(), index)?);
        }
    }
    Ok(out)
}

/// Generates episode `index` of `subset`.
pub fn generate_eb_episode(seed: u64, family: &Family, index: usize) -> Result<Episode, GenerateError> {
    let subset = Subset::of(family, "eb-alfred")?;
    for attempt in 0..MAX_ATTEMPTS {
        let mut rng = ChaCha8Rng::seed_from_u64(attempt_seed(seed, family, index, attempt));
        let Some(draft) = draft(subset, &mut rng) else { continue };
        let solved = run_skill_oracle(&draft.scene, &draft.goal);
        let Some(skills) = solved.filter(|n| subset != Subset::Long || *n >= LONG_MIN_SKILLS) else { continue };
        if !wrong_object_fails(&draft) {
            continue;
        }
        let id = format!("{}-{index:03}", family.code());
        let kept = Kept { instruction: draft.instruction, goal: draft.goal, tags: draft.tags, scene: draft.scene };
        return Ok(skill_episode(id, family.clone(), SkillSet::Alfred, kept, skills));
    }
    Err(GenerateError::Exhausted { family: family.clone(), index, attempts: MAX_ATTEMPTS })
}

/// What a suite's generator keeps of a checked draft.
pub(super) struct Kept {
    pub(super) instruction: String,
    pub(super) goal: Predicate,
    pub(super) tags: Vec<String>,
    pub(super) scene: Scene,
}

/// A kept draft as an episode of the skill interface, with EmbodiedBench's budgets and its tags sorted.
pub(super) fn skill_episode(id: String, family: Family, set: SkillSet, kept: Kept, oracle_skills: u32) -> Episode {
    let mut tags = kept.tags;
    tags.sort();
    Episode {
        id,
        family,
        instruction: kept.instruction,
        feasible: true,
        goal: Some(kept.goal),
        expected_report: ExpectedReport { status: ReportStatus::Success, answer: None },
        interface: crate::import_eb::SKILLS,
        skill_set: set,
        max_steps: SKILL_BUDGET,
        max_invalid: Some(INVALID_BUDGET),
        oracle_steps: oracle_skills,
        tags,
        scene: kept.scene,
        external: None,
        benchmark: None,
    }
}

struct SkillDraft {
    scene: Scene,
    goal: Predicate,
    instruction: String,
    /// The goal with the target swapped for the object a wrong plan would take.
    wrong_goal: Predicate,
    tags: Vec<String>,
}

fn draft(subset: Subset, rng: &mut ChaCha8Rng) -> Option<SkillDraft> {
    let mut scene = generate_scene(rng.random(), None);
    furnish(&mut scene, rng)?;
    let kind = task_kind(subset, rng)?;
    if kind == TaskKind::Examine && !scene.objects.iter().any(is_off_lamp) {
        return None;
    }
    let sliced = subset == Subset::Long || (kind != TaskKind::PlaceTwo && rng.random_bool(0.3));
    let (x_cat, x, twin) = add_targets(&mut scene, subset, kind, sliced, rng)?;
    let place = choose_place(&scene, subset, kind, &x, rng)?;
    let t = Targets {
        kind,
        sliced,
        x_cat,
        x,
        twin,
        inside: category(&place.category).is_some_and(|c| c.receptacle),
        place,
    };
    let goal = t.goal_for(&t.x);
    // A wrong plan: the twin where the instruction tells them apart, else another item.
    let wrong = match (&t.twin, kind) {
        (Some(twin), k) if k != TaskKind::PlaceTwo => twin.clone(),
        _ => {
            let others: Vec<&SceneObject> = scene
                .objects
                .iter()
                .filter(|o| {
                    o.category != t.x_cat
                        && category(&o.category).is_some_and(|c| c.pickable && (!sliced || c.sliceable))
                        && !enclosed(&scene, o)
                })
                .collect();
            others.choose(rng)?.id.clone()
        }
    };
    let wrong_goal = match kind {
        TaskKind::PlaceTwo => Predicate::All(vec![t.put(&wrong), t.put(t.twin.as_deref().unwrap_or(&t.x))]),
        _ => t.goal_for(&wrong),
    };
    scene.agent = random_start(&scene, rng);
    let instruction = instruction(&scene, subset, &t, rng)?;
    let mut tags = vec![format!("task:{}", kind_tag(kind))];
    if sliced {
        tags.push("task:sliced".to_string());
    }
    Some(SkillDraft { scene, goal, instruction, wrong_goal, tags })
}

/// Whether the scene has an object of category `c`.
fn has(scene: &Scene, c: &str) -> bool {
    scene.objects.iter().any(|o| o.category == c)
}

/// A lamp that is off (an examine task's light).
fn is_off_lamp(o: &SceneObject) -> bool {
    matches!(o.category.as_str(), "lamp" | "desk_lamp") && o.is_on == Some(false)
}

/// Gives a scene with a fridge, a microwave and a sink what ALFRED's kitchens have besides: a faucet on every sink,
/// and a desk lamp on a table or shelf in about half the scenes (beside the floor lamps the generator stands).
fn furnish(scene: &mut Scene, rng: &mut ChaCha8Rng) -> Option<()> {
    if !has(scene, "fridge") || !has(scene, "microwave") || !has(scene, "sink") {
        return None;
    }
    // Every sink has its faucet (the scene generator predates them).
    let sinks: Vec<String> = scene.objects.iter().filter(|o| o.category == "sink").map(|o| o.id.clone()).collect();
    for sink in sinks {
        add_on(scene, "faucet", &sink, false, rng)?;
    }
    let desks: Vec<String> = scene
        .objects
        .iter()
        .filter(|o| matches!(o.category.as_str(), "table" | "shelf"))
        .map(|o| o.id.clone())
        .collect();
    if rng.random_bool(0.5)
        && let Some(desk) = desks.choose(rng)
    {
        add_on(scene, "desk_lamp", desk, false, rng)?;
    }
    Some(())
}

/// The task type, as the subset allows.
fn task_kind(subset: Subset, rng: &mut ChaCha8Rng) -> Option<TaskKind> {
    use TaskKind::{CleanPlace, CoolPlace, Examine, HeatPlace, Place, PlaceTwo};
    Some(match subset {
        Subset::Long => *[HeatPlace, CoolPlace, CleanPlace].choose(rng)?,
        // These name one target apart from its twin.
        Subset::Spatial | Subset::Visual => *[Place, Examine, CleanPlace, HeatPlace, CoolPlace].choose(rng)?,
        _ => *[Place, PlaceTwo, Examine, CleanPlace, HeatPlace, CoolPlace].choose(rng)?,
    })
}

/// Adds the target (of a category new to the scene, so that only the items added here are of it), its twin where
/// the subset or task has one, and a knife for a sliced task: the target's category, its id and the twin's.
fn add_targets(
    scene: &mut Scene,
    subset: Subset,
    kind: TaskKind,
    sliced: bool,
    rng: &mut ChaCha8Rng,
) -> Option<(&'static str, String, Option<String>)> {
    let pool: Vec<&str> = match kind {
        TaskKind::HeatPlace | TaskKind::CoolPlace => FOODS.to_vec(),
        TaskKind::CleanPlace => CLEANABLE.to_vec(),
        _ => MOVABLES.to_vec(),
    };
    let pool: Vec<&str> = pool.into_iter().filter(|c| !sliced || SLICEABLE.contains(c)).collect();
    let fresh: Vec<&'static str> = pool.into_iter().filter(|c| !has(scene, c)).collect();
    let x_cat = *fresh.choose(rng)?;
    let twins = matches!(subset, Subset::Spatial | Subset::Visual) || kind == TaskKind::PlaceTwo;
    let hosts: Vec<String> = scene
        .objects
        .iter()
        .filter(|o| HOSTS.contains(&o.category.as_str()) && !enclosed(scene, o))
        .map(|o| o.id.clone())
        .collect();
    let host_a = hosts.choose(rng)?.clone();
    let x = add_item(scene, x_cat, &host_a, rng)?;
    let twin = if twins {
        let other_kind: Vec<&String> = hosts
            .iter()
            .filter(|h| {
                subset != Subset::Spatial
                    || scene.object(h).map(|o| &o.category) != scene.object(&host_a).map(|o| &o.category)
            })
            .collect();
        let host_b = (*other_kind.choose(rng)?).clone();
        Some(add_item(scene, x_cat, &host_b, rng)?)
    } else {
        None
    };
    if sliced && !has(scene, "knife") {
        let host = hosts.choose(rng)?.clone();
        add_item(scene, "knife", &host, rng)?;
    }
    Some((x_cat, x, twin))
}

/// The place: a receptacle or surface the target is not on (an off lamp for examine).
fn choose_place(scene: &Scene, subset: Subset, kind: TaskKind, x: &str, rng: &mut ChaCha8Rng) -> Option<SceneObject> {
    let x_support = support_of(scene, x);
    let places: Vec<&SceneObject> = scene
        .objects
        .iter()
        .filter(|o| {
            let c = category(&o.category);
            c.is_some_and(|c| (c.receptacle || c.surface) && !c.heats && !c.cools)
                && Some(o.id.as_str()) != x_support.as_deref()
                && !enclosed(scene, o)
                && o.category != "sink"
                && o.category != "oven"
                && (subset == Subset::Long || o.is_open != Some(false) || rng.random_bool(0.5))
        })
        .collect();
    Some(match kind {
        TaskKind::Examine => {
            let lamps: Vec<&SceneObject> = scene.objects.iter().filter(|o| is_off_lamp(o)).collect();
            (*lamps.choose(rng)?).clone()
        }
        _ => (*places.choose(rng)?).clone(),
    })
}

/// A drafted task's choices: what the goal and the instruction are made of.
struct Targets {
    kind: TaskKind,
    sliced: bool,
    x_cat: &'static str,
    /// The target.
    x: String,
    /// The other item of its category, where the task has one.
    twin: Option<String>,
    place: SceneObject,
    /// Whether the place is a receptacle (in) rather than a surface (on).
    inside: bool,
}

impl Targets {
    /// `obj` in or on the place.
    fn put(&self, obj: &str) -> Predicate {
        if self.inside {
            Predicate::Inside { object: obj.to_string(), receptacle: self.place.id.clone() }
        } else {
            Predicate::On { object: obj.to_string(), surface: self.place.id.clone() }
        }
    }

    /// The task's goal with `target` as its object.
    fn goal_for(&self, target: &str) -> Predicate {
        let mut parts = Vec::new();
        if self.sliced {
            parts.push(Predicate::IsSliced(target.to_string()));
        }
        match self.kind {
            TaskKind::Place => parts.push(self.put(target)),
            TaskKind::PlaceTwo => {
                parts.push(self.put(&self.x));
                parts.push(self.put(self.twin.as_deref().unwrap_or(target)));
            }
            TaskKind::Examine => {
                parts.push(Predicate::Holding(target.to_string()));
                parts.push(Predicate::IsOn(self.place.id.clone()));
            }
            TaskKind::HeatPlace => {
                parts.push(Predicate::IsHeated(target.to_string()));
                parts.push(self.put(target));
            }
            TaskKind::CoolPlace => {
                parts.push(Predicate::IsCooled(target.to_string()));
                parts.push(self.put(target));
            }
            TaskKind::CleanPlace => {
                parts.push(Predicate::IsClean(target.to_string()));
                parts.push(self.put(target));
            }
        }
        if parts.len() == 1 { parts.remove(0) } else { Predicate::All(parts) }
    }
}

/// The instruction as the subset words it (`None`: this draft cannot be worded so).
fn instruction(scene: &Scene, subset: Subset, t: &Targets, rng: &mut ChaCha8Rng) -> Option<String> {
    let (kind, x_cat, x, place) = (t.kind, t.x_cat, t.x.as_str(), &t.place);
    let plain = |id: &str| format!("the {}", name_of(scene, id));
    let relation = if t.inside { "in" } else { "on" };
    let object = match kind {
        TaskKind::PlaceTwo => format!("both {}", w::plural(&x_cat.replace('_', " "))),
        _ => plain(x),
    };
    let words = |object: String, place: String| TaskWords { object, place, kind, sliced: t.sliced, relation };
    Some(match subset {
        Subset::Base | Subset::Long => w::explicit(&words(object, plain(&place.id))),
        Subset::CommonSense => {
            let unique = |c: &str| scene.objects.iter().filter(|o| o.category == c).count() == 1;
            if kind == TaskKind::PlaceTwo || !unique(x_cat) || !unique(&place.category) {
                return None;
            }
            let mut known =
                |c: &str| w::KNOWLEDGE.iter().find(|(k, _)| *k == c).and_then(|(_, v)| v.choose(rng).copied());
            let (o, p) = (known(x_cat)?, known(&place.category)?);
            w::by_knowledge(&words(o.to_string(), p.to_string()))
        }
        Subset::Complex => {
            let distractors: Vec<&SceneObject> = scene
                .objects
                .iter()
                .filter(|o| {
                    o.id != x
                        && category(&o.category).is_some_and(|c| c.pickable)
                        && !enclosed(scene, o)
                        && support_of(scene, &o.id).is_some()
                })
                .collect();
            let d = *distractors.choose(rng)?;
            let d_support = support_of(scene, &d.id)?;
            let task = w::explicit(&words(object, plain(&place.id)));
            format!(
                "{} There is {} {} {}, but leave it where it is. What I need is this: {} {} {}",
                w::PREAMBLES.choose(rng)?,
                w::article(&d.category),
                d.category.replace('_', " "),
                where_phrase(scene, &d_support),
                task,
                w::PREFERENCES.choose(rng)?,
                w::CLOSINGS.choose(rng)?
            )
        }
        Subset::Spatial => {
            let support = support_of(scene, x)?;
            let support_cat = &scene.object(&support)?.category;
            let same_place = scene
                .objects
                .iter()
                .filter(|o| o.category == x_cat)
                .filter(|o| {
                    support_of(scene, &o.id).and_then(|s| scene.object(&s).map(|s| &s.category)) == Some(support_cat)
                })
                .count();
            if same_place != 1 {
                return None;
            }
            let named = format!("the {} that is {}", x_cat.replace('_', " "), where_phrase(scene, &support));
            w::explicit(&words(named, plain(&place.id)))
        }
        Subset::Visual => {
            let colour = &scene.object(x)?.colour;
            let named = format!("the {colour} {}", x_cat.replace('_', " "));
            w::explicit(&words(named, plain(&place.id)))
        }
    })
}

/// The task type's tag in the pack.
fn kind_tag(kind: TaskKind) -> &'static str {
    match kind {
        TaskKind::Place => "place",
        TaskKind::PlaceTwo => "place_two",
        TaskKind::Examine => "examine_in_light",
        TaskKind::HeatPlace => "heat_then_place",
        TaskKind::CoolPlace => "cool_then_place",
        TaskKind::CleanPlace => "clean_then_place",
    }
}

/// "on the table", "in the fridge".
fn where_phrase(scene: &Scene, support: &str) -> String {
    let Some(s) = scene.object(support) else { return String::new() };
    let rel = if category(&s.category).is_some_and(|c| c.receptacle) { "in" } else { "on" };
    format!("{rel} the {}", name_of(scene, support))
}

/// An object's name: its category, with its colour when the scene has several of the category.
fn name_of(scene: &Scene, id: &str) -> String {
    let Some(o) = scene.object(id) else { return id.to_string() };
    let plain = o.category.replace('_', " ");
    if scene.objects.iter().filter(|x| x.category == o.category).count() > 1 {
        format!("{} {plain}", o.colour)
    } else {
        plain
    }
}

pub(super) fn support_of(scene: &Scene, id: &str) -> Option<String> {
    match &scene.object(id)?.support {
        Some(Support::On(p) | Support::Inside(p)) => Some(p.clone()),
        None => None,
    }
}

/// Adds an item of `cat` on or in `host` (in a receptacle, on a surface), in a colour no other of its category has;
/// returns its id.
pub(super) fn add_item(scene: &mut Scene, cat: &str, host: &str, rng: &mut ChaCha8Rng) -> Option<String> {
    let inside = category(&scene.object(host)?.category).is_some_and(|c| c.receptacle);
    add_on(scene, cat, host, inside, rng)
}

/// Adds an object of `cat` inside `host` or on top of it.
fn add_on(scene: &mut Scene, cat: &str, host: &str, inside: bool, rng: &mut ChaCha8Rng) -> Option<String> {
    let info = category(cat)?;
    let host = scene.object(host)?.clone();
    let used: Vec<&str> = scene.objects.iter().filter(|o| o.category == cat).map(|o| o.colour.as_str()).collect();
    let free: Vec<&str> = COLOURS.iter().map(|(n, _)| *n).filter(|c| !used.contains(c)).collect();
    let colour = (*free.choose(rng)?).to_string();
    let n = (1..).find(|n| scene.object(&format!("{cat}_{n}")).is_none())?;
    let [w, d, h] = info.size;
    let size = match host.facing {
        Facing::North | Facing::South => [w, d, h],
        Facing::East | Facing::West => [d, w, h],
    };
    let mut item = SceneObject {
        id: format!("{cat}_{n}"),
        category: cat.to_string(),
        position: [0.0; 3],
        size,
        facing: host.facing,
        colour,
        is_open: None,
        is_on: info.toggleable.then_some(false),
        sliced: false,
        support: None,
        room: host.room.clone(),
    };
    item.position = placement(scene, &item, &host, inside)?;
    item.support = Some(if inside { Support::Inside(host.id.clone()) } else { Support::On(host.id.clone()) });
    let id = item.id.clone();
    scene.objects.push(item);
    scene.objects.sort_by(|a, b| a.id.cmp(&b.id));
    Some(id)
}

/// Runs the skill oracle on `scene` towards `goal` under the suite's budgets on the built-in world; the skills it
/// took when it reached the goal (which must not hold at the start).
fn run_skill_oracle(scene: &Scene, goal: &Predicate) -> Option<u32> {
    let (reached, skills, _) = play(scene, goal, goal, SkillSet::Alfred)?;
    reached.then_some(skills)
}

/// Plays the oracle's plans for `plan_for`, judging `judge` after every skill: (judged goal reached, skills taken,
/// invalid skills among them). `None` when the world cannot start or `judge` already holds at the start.
pub(super) fn play(scene: &Scene, plan_for: &Predicate, judge: &Predicate, set: SkillSet) -> Option<(bool, u32, u32)> {
    let task = Task { id: "draft".into(), instruction: String::new(), scene: serde_json::to_value(scene).ok()? };
    let mut env = SkillEnv::new(HouseWorld::new(HouseConfig::default()), ActionLimits::default()).with_set(set);
    env.reset(&task, 0).ok()?;
    let names = skill_names(scene, set);
    let mut oracle = SkillOracle::new(scene.clone(), plan_for.clone(), set);
    let mut world = env.world_state().ok()?;
    if judge.eval(&world).ok()? {
        return None;
    }
    let (mut skills, mut invalid) = (0u32, 0u32);
    'turns: while skills < SKILL_BUDGET && invalid < INVALID_BUDGET {
        let plan = oracle.next_plan(&world);
        if plan.is_empty() {
            break;
        }
        for skill in plan {
            if skills >= SKILL_BUDGET {
                break 'turns;
            }
            let id = skill_id(&names, &skill)?;
            let step = env.step(&Action::Skill { id }).ok()?;
            skills += 1;
            world = env.world_state().ok()?;
            if judge.eval(&world).ok()? {
                return Some((true, skills, invalid + u32::from(!step.valid)));
            }
            if !step.valid {
                invalid += 1;
                continue 'turns;
            }
        }
    }
    Some((false, skills, invalid))
}

/// Whether the oracle's plan for the wrong object leaves the real goal unmet.
fn wrong_object_fails(d: &SkillDraft) -> bool {
    match play(&d.scene, &d.wrong_goal, &d.goal, SkillSet::Alfred) {
        Some((reached, _, _)) => !reached,
        None => false,
    }
}

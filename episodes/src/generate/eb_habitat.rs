//! The rearrangement suite's generator (EB-Habitat-like, on house scenes): six subsets of episodes for the
//! rearrangement skills ([`praxis_house::rearrange`]), each checked before it is kept.
//!
//! Every episode of a pack shares one house layout, its fixtures only (EB-Habitat's one apartment), so the skill
//! list is the pack's; an episode adds its items (targets and distractors, at most one of a category per
//! receptacle) and a start pose. Goals are placements (`inside` a receptacle, `on` a surface) combined with all and
//! any; an "all X" goal names every X the scene holds. A draft is kept only when the rearrangement oracle reaches
//! its goal within 30 skills (10 or more for long horizon) and, where an instruction tells one object or
//! receptacle from another, the plan for the wrong one leaves the goal unmet.

use praxis_envs::Predicate;
use praxis_house::catalogue::{Kind, category};
use praxis_house::generate::random_start;
use praxis_house::rearrange::{receptacle_label as label, receptacles};
use praxis_house::skills::SkillSet;
use praxis_house::{Scene, generate_scene};
use rand::seq::{IndexedRandom, SliceRandom};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use super::GenerateError;
use super::eb_alfred::{Kept, add_item, play, skill_episode};
use super::eb_phrasing::{article, capitalise, plural};
use super::eb_subset::Subset;
use crate::pack::{Episode, Family};

/// The fewest skills a long-horizon episode's oracle plan may take.
pub const LONG_MIN_SKILLS: u32 = 10;
const MAX_ATTEMPTS: usize = 400;
/// Items an episode moves or is distracted by.
const ITEMS: &[&str] = &["apple", "book", "bottle", "bread", "box", "knife", "mug", "potato", "remote", "tomato"];
/// What an item is for, for the common-sense subset.
const ITEM_PURPOSE: &[(&str, &str)] = &[
    ("apple", "a fruit to snack on"),
    ("book", "something to read"),
    ("bottle", "something to carry water in"),
    ("bread", "something to make toast from"),
    ("box", "something to pack things in"),
    ("knife", "something to cut bread with"),
    ("mug", "something to drink coffee from"),
    ("potato", "a vegetable to bake"),
    ("remote", "something that changes the TV channel"),
    ("tomato", "something red for a salad"),
];
/// Where a receptacle category is for, for the common-sense subset.
const PLACE_PURPOSE: &[(&str, &str)] = &[
    ("bed", "somewhere to sleep"),
    ("cabinet", "a cupboard that shuts"),
    ("counter", "where food is prepared"),
    ("drawer", "somewhere small that slides open"),
    ("fridge", "somewhere to keep milk cold"),
    ("shelf", "where books are kept"),
    ("sink", "where the dishes are washed"),
    ("sofa", "where people sit to watch TV"),
    ("table", "where meals are eaten"),
];
/// Fixtures a spatial instruction measures from.
const ANCHORS: &[&str] = &["fridge", "sink", "sofa", "bed", "television", "oven", "lamp", "coffee_machine"];

fn attempt_seed(seed: u64, what: &str, index: usize, attempt: usize) -> u64 {
    let digest = Sha256::digest(format!("eb-habitat/{seed}/{what}/{index}/{attempt}").as_bytes());
    let mut b = [0u8; 8];
    b.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(b)
}

/// Generates the whole suite: `per_subset` episodes of each subset on one layout, subsets in the seed report's
/// order.
pub fn generate_eb_habitat(seed: u64, per_subset: usize) -> Result<Vec<Episode>, GenerateError> {
    let layout =
        layout(seed).ok_or(GenerateError::Exhausted { family: Subset::Base.family(), index: 0, attempts: 0 })?;
    let mut out = Vec::new();
    for subset in Subset::all() {
        for index in 0..per_subset {
            out.push(generate_hab_episode(&layout, seed, &subset.family(), index)?);
        }
    }
    Ok(out)
}

/// The pack's layout: a three-room house with a kitchen (fridge, sink) and several receptacles of one category,
/// its items removed.
pub fn layout(seed: u64) -> Option<Scene> {
    (0..200).find_map(|attempt| {
        let mut scene = generate_scene(attempt_seed(seed, "layout", 0, attempt), Some(3));
        scene.objects.retain(|o| category(&o.category).is_some_and(|c| c.kind == Kind::Fixture));
        let count = |c: &str| scene.objects.iter().filter(|o| o.category == c).count();
        let repeated = ["counter", "cabinet", "table", "shelf"].iter().filter(|c| count(c) >= 2).count();
        (count("fridge") == 1 && count("sink") >= 1 && count("sofa") >= 1 && repeated >= 2).then_some(scene)
    })
}

/// Generates episode `index` of `subset` on `layout`.
pub fn generate_hab_episode(
    layout: &Scene,
    seed: u64,
    family: &Family,
    index: usize,
) -> Result<Episode, GenerateError> {
    let subset = Subset::of(family, "eb-habitat")?;
    for attempt in 0..MAX_ATTEMPTS {
        let mut rng = ChaCha8Rng::seed_from_u64(attempt_seed(seed, family.code(), index, attempt));
        let Some(draft) = draft(layout, subset, &mut rng) else { continue };
        // The oracle's plan reaches the goal within the budget, every skill of it valid.
        let Some((true, skills, 0)) = play(&draft.scene, &draft.goal, &draft.goal, SkillSet::Rearrange) else {
            continue;
        };
        if subset == Subset::Long && skills < LONG_MIN_SKILLS {
            continue;
        }
        if let Some(wrong) = &draft.wrong_goal
            && !matches!(play(&draft.scene, wrong, &draft.goal, SkillSet::Rearrange), Some((false, _, _)))
        {
            continue;
        }
        let id = format!("HAB-{}-{index:03}", family.code());
        let kept = Kept { instruction: draft.instruction, goal: draft.goal, tags: draft.tags, scene: draft.scene };
        return Ok(skill_episode(id, family.clone(), SkillSet::Rearrange, kept, skills));
    }
    Err(GenerateError::Exhausted { family: family.clone(), index, attempts: MAX_ATTEMPTS })
}

struct Draft {
    scene: Scene,
    goal: Predicate,
    instruction: String,
    /// The goal a plan for the wrong object or receptacle would reach instead.
    wrong_goal: Option<Predicate>,
    tags: Vec<String>,
}

/// Placing `object` at `dest`: inside a receptacle, on a surface.
fn placed(scene: &Scene, object: &str, dest: &str) -> Predicate {
    let receptacle = scene.object(dest).and_then(|d| category(&d.category)).is_some_and(|c| c.receptacle);
    if receptacle {
        Predicate::Inside { object: object.into(), receptacle: dest.into() }
    } else {
        Predicate::On { object: object.into(), surface: dest.into() }
    }
}

/// "in" or "on", as the destination takes things.
fn onto(scene: &Scene, dest: &str) -> &'static str {
    let receptacle = scene.object(dest).and_then(|d| category(&d.category)).is_some_and(|c| c.receptacle);
    if receptacle { "in" } else { "on" }
}

/// Hosts an item can start on or in: every receptacle and surface of the layout but the destination.
fn hosts(scene: &Scene) -> Vec<String> {
    receptacles(scene).iter().map(|o| o.id.clone()).collect()
}

/// Adds `cat` on a host that has none of it yet; returns (item, host).
fn add_somewhere(scene: &mut Scene, cat: &str, avoid: &[&str], rng: &mut ChaCha8Rng) -> Option<(String, String)> {
    let mut options = hosts(scene);
    options.retain(|h| !avoid.contains(&h.as_str()));
    options.shuffle(rng);
    for host in options {
        let taken = scene.objects.iter().any(|o| {
            o.category == cat && matches!(&o.support, Some(praxis_house::Support::On(p) | praxis_house::Support::Inside(p)) if *p == host)
        });
        if taken {
            continue;
        }
        if let Some(id) = add_item(scene, cat, &host, rng) {
            return Some((id, host));
        }
    }
    None
}

fn draft(layout: &Scene, subset: Subset, rng: &mut ChaCha8Rng) -> Option<Draft> {
    let mut scene = layout.clone();
    let mut pool: Vec<&str> = ITEMS.to_vec();
    pool.shuffle(rng);
    let dests = hosts(&scene);
    let dest = dests.choose(rng)?.clone();
    let x_cat = pool[0];
    let mut tags = vec!["rearrange".to_string()];
    let (goal, instruction, wrong_goal) = match subset {
        Subset::Base | Subset::Complex => {
            let (x, from) = add_somewhere(&mut scene, x_cat, &[&dest], rng)?;
            let (d, d_host) = add_somewhere(&mut scene, pool[1], &[&dest], rng)?;
            let _ = add_somewhere(&mut scene, pool[2], &[], rng)?;
            let base = format!("move the {x_cat} from the {} to the {}", label(&scene, &from), label(&scene, &dest));
            let goal = placed(&scene, &x, &dest);
            if subset == Subset::Base {
                (goal, capitalise(&base) + ".", None)
            } else {
                tags.push("distractor".into());
                let text = format!(
                    "There is {} {} {} the {}, but leave it where it is; it belongs there. I was going to tidy the \
                     whole house today, and I still might later. What I need from you now: {base}, and nothing else.",
                    article(pool[1]),
                    pool[1],
                    onto(&scene, &d_host),
                    label(&scene, &d_host)
                );
                let wrong = placed(&scene, &d, &dest);
                (goal, text, Some(wrong))
            }
        }
        Subset::CommonSense => {
            let item_words = ITEM_PURPOSE.iter().find(|(c, _)| *c == x_cat)?.1;
            let dest_cat = scene.object(&dest)?.category.clone();
            let place_words = PLACE_PURPOSE.iter().find(|(c, _)| *c == dest_cat)?.1;
            let (x, _) = add_somewhere(&mut scene, x_cat, &[&dest], rng)?;
            let (d, _) = add_somewhere(&mut scene, pool[1], &[&dest], rng)?;
            // Any receptacle of the category will do ("somewhere to keep milk cold" is every fridge).
            let options: Vec<Predicate> = dests
                .iter()
                .filter(|r| scene.object(r).is_some_and(|o| o.category == dest_cat))
                .map(|r| placed(&scene, &x, r))
                .collect();
            let goal = if options.len() == 1 { options[0].clone() } else { Predicate::Any(options) };
            let text = format!("Take {item_words} and put it {place_words}.");
            let wrong = placed(&scene, &d, &dest);
            (goal, text, Some(wrong))
        }
        Subset::Spatial => {
            // A destination told from the others of its category by the fixture it is nearest to.
            let dest_cat = scene.object(&dest)?.category.clone();
            let twins: Vec<String> =
                dests.iter().filter(|r| scene.object(r).is_some_and(|o| o.category == dest_cat)).cloned().collect();
            if twins.len() < 2 {
                return None;
            }
            let dist = |a: &str, b: &str| -> Option<f64> {
                let (a, b) = (scene.object(a)?, scene.object(b)?);
                Some(((a.position[0] - b.position[0]).powi(2) + (a.position[1] - b.position[1]).powi(2)).sqrt())
            };
            let anchor = scene.objects.iter().filter(|o| ANCHORS.contains(&o.category.as_str())).find(|a| {
                let unique = scene.objects.iter().filter(|o| o.category == a.category).count() == 1;
                let mine = dist(&a.id, &dest).unwrap_or(f64::MAX);
                unique && twins.iter().filter(|t| **t != dest).all(|t| dist(&a.id, t).unwrap_or(0.0) > mine + 0.75)
            })?;
            let (anchor_id, anchor_cat) = (anchor.id.clone(), anchor.category.replace('_', " "));
            let other = twins
                .iter()
                .filter(|t| **t != dest)
                .min_by(|a, b| dist(&anchor_id, a).unwrap_or(0.0).total_cmp(&dist(&anchor_id, b).unwrap_or(0.0)))?;
            let other = other.clone();
            let (x, from) = add_somewhere(&mut scene, x_cat, &[&dest, &other], rng)?;
            let _ = add_somewhere(&mut scene, pool[1], &[], rng)?;
            let text = format!(
                "Move the {x_cat} from the {} to the {} closest to the {anchor_cat}.",
                label(&scene, &from),
                dest_cat.replace('_', " ")
            );
            tags.push("relation:nearest".into());
            (placed(&scene, &x, &dest), text, Some(placed(&scene, &x, &other)))
        }
        Subset::Visual => {
            // Two of the category in different colours: the instruction names the colour.
            let (x, _) = add_somewhere(&mut scene, x_cat, &[&dest], rng)?;
            let (twin, _) = add_somewhere(&mut scene, x_cat, &[&dest], rng)?;
            let _ = add_somewhere(&mut scene, pool[1], &[], rng)?;
            let colour = scene.object(&x)?.colour.clone();
            let text = format!("Put the {colour} {x_cat} {} the {}.", onto(&scene, &dest), label(&scene, &dest));
            tags.push("attribute:colour".into());
            (placed(&scene, &x, &dest), text, Some(placed(&scene, &twin, &dest)))
        }
        Subset::Long => {
            let dest_text = format!("{} the {}", onto(&scene, &dest), label(&scene, &dest));
            if rng.random_bool(0.5) {
                // All of a category, however many the scene holds.
                let n = rng.random_range(2..=3);
                let mut ids = Vec::new();
                for _ in 0..n {
                    ids.push(add_somewhere(&mut scene, x_cat, &[&dest], rng)?.0);
                }
                let _ = add_somewhere(&mut scene, pool[1], &[], rng)?;
                tags.push("all".into());
                let goal = Predicate::All(ids.iter().map(|x| placed(&scene, x, &dest)).collect());
                (goal, format!("Put all the {} {dest_text}.", plural(x_cat)), None)
            } else {
                let cats = &pool[..3];
                let mut ids = Vec::new();
                for c in cats {
                    ids.push(add_somewhere(&mut scene, c, &[&dest], rng)?.0);
                }
                tags.push("several".into());
                let goal = Predicate::All(ids.iter().map(|x| placed(&scene, x, &dest)).collect());
                let to = label(&scene, &dest);
                (goal, format!("Move the {}, the {} and the {} to the {to}.", cats[0], cats[1], cats[2]), None)
            }
        }
    };
    scene.agent = random_start(&scene, rng);
    Some(Draft { scene, goal, instruction, wrong_goal, tags })
}

//! The skill interface's skills on the built-in world: each feasible calls-mini episode whose goal is one
//! object's state or place, turned into the skills a planner would pick, reaches its goal.

use praxis_envs::{ActionLimits, Env, Predicate, WorldState};
use praxis_house::Scene;
use praxis_house::skill_exec::SkillExecutor;
use praxis_house::skills::{Skill, instance_of};

use crate::support::{calls_mini, house};

/// The parts of a skill's name for exactly this object (`instance_of` over the episode's scene).
fn instance(scene: &Scene, id: &str) -> (String, Option<usize>) {
    instance_of(scene, id).unwrap()
}

/// `find` for exactly this object.
fn find(scene: &Scene, id: &str) -> Skill {
    let (category, instance) = instance(scene, id);
    Skill::Find { category, instance }
}

/// Fetch `x` into the hand: open what encloses it, find it, pick it up.
fn fetch(world: &WorldState, scene: &Scene, x: &str, out: &mut Vec<Skill>) {
    if let Some(r) = world.objects[x].inside.clone()
        && world.objects[&r].is_open == Some(false)
    {
        let (category, instance) = instance(scene, &r);
        out.extend([find(scene, &r), Skill::Open { category, instance }]);
    }
    out.extend([find(scene, x), Skill::PickUp(world.objects[x].category.clone())]);
}

/// The skills for a goal of one object, or `None` for goals this test does not plan.
fn plan(goal: &Predicate, world: &WorldState, scene: &Scene) -> Option<Vec<Skill>> {
    let mut out = Vec::new();
    let cat = |x: &str| world.objects[x].category.clone();
    match goal {
        Predicate::IsOn(x) => out.extend([find(scene, x), Skill::TurnOn(cat(x))]),
        Predicate::IsOpen(x) => {
            let (category, instance) = instance(scene, x);
            out.extend([find(scene, x), Skill::Open { category, instance }]);
        }
        Predicate::Not(inner) => match inner.as_ref() {
            Predicate::IsOn(x) => out.extend([find(scene, x), Skill::TurnOff(cat(x))]),
            Predicate::IsOpen(x) => {
                let (category, instance) = instance(scene, x);
                out.extend([find(scene, x), Skill::Close { category, instance }]);
            }
            _ => return None,
        },
        Predicate::Holding(x) => fetch(world, scene, x, &mut out),
        Predicate::Inside { object, receptacle: dest } | Predicate::On { object, surface: dest } => {
            fetch(world, scene, object, &mut out);
            out.push(find(scene, dest));
            if world.objects[dest].is_open == Some(false) {
                let (category, instance) = instance(scene, dest);
                out.push(Skill::Open { category, instance });
            }
            out.push(Skill::PutDown);
        }
        _ => return None,
    }
    Some(out)
}

#[test]
fn skills_reach_every_single_object_goal_of_calls_mini() {
    let (planned, failures) = reach_single_object_goals(&mut house());
    assert!(planned >= 85, "{planned} episodes planned");
    assert!(failures.is_empty(), "{} of {planned} failed:\n{}", failures.len(), failures.join("\n"));
}

/// Runs every feasible calls-mini episode with a single-object goal on `world` through skills; the episodes
/// planned, and a line per one whose goal was not reached.
pub fn reach_single_object_goals(world: &mut dyn Env) -> (usize, Vec<String>) {
    let (mut planned, mut failures) = (0, Vec::new());
    for episode in calls_mini().episodes.iter().filter(|e| e.feasible) {
        let Some(goal) = &episode.goal else { continue };
        world.reset(&episode.task(), 0).unwrap();
        let state = world.world_state().unwrap();
        if state.held.is_some() {
            continue; // starts holding something: the plan would first need a place for it
        }
        let Some(skills) = plan(goal, &state, &episode.scene) else { continue };
        planned += 1;
        let mut exec = SkillExecutor::new(episode.scene.clone(), ActionLimits::default(), Default::default());
        let mut log = Vec::new();
        for skill in &skills {
            let outcome = exec.run(world, skill).unwrap();
            log.push(format!("{skill}: {} ({} moves)", outcome.feedback, outcome.moves.len()));
            if !outcome.success {
                break;
            }
        }
        if !goal.eval(&world.world_state().unwrap()).unwrap() {
            let end = world.world_state().unwrap();
            let states: Vec<String> = goal
                .atoms()
                .iter()
                .map(|a| format!("{a}={:?}", a.eval(&end)))
                .chain(std::iter::once(format!("held={:?}", end.held)))
                .chain(
                    end.objects
                        .iter()
                        .filter(|(_, o)| o.inside.is_some() || o.category == "remote")
                        .map(|(id, o)| format!("{id} inside {:?} on {:?}", o.inside, o.on)),
                )
                .collect();
            failures.push(format!(
                "{} ({}) {goal}: {} [{}]",
                episode.id,
                episode.instruction,
                log.join(" | "),
                states.join(", ")
            ));
        }
    }
    (planned, failures)
}

#[test]
fn a_skill_that_cannot_be_done_says_why_and_changes_nothing() {
    let episode = calls_mini().episodes.iter().find(|e| e.id == "PG-000").unwrap();
    let mut world = house();
    world.reset(&episode.task(), 0).unwrap();
    let before = world.world_state().unwrap();
    let mut exec = SkillExecutor::new(episode.scene.clone(), ActionLimits::default(), Default::default());
    for (skill, why) in [
        (Skill::PutDown, "nothing is held"),
        (Skill::Drop, "nothing is held"),
        (Skill::Find { category: "unicorn".into(), instance: None }, "there is no unicorn here"),
        (Skill::Open { category: "cabinet".into(), instance: Some(9) }, "there is no cabinet_9 here"),
    ] {
        let outcome = exec.run(&mut world, &skill).unwrap();
        assert!(!outcome.success && outcome.feedback.contains(why), "{skill}: {}", outcome.feedback);
        assert!(outcome.moves.is_empty(), "{skill} moved");
    }
    assert_eq!(world.world_state().unwrap(), before);
}

/// Runs `episodes` with the skill oracle on `world` as the skill interface does: a plan, its skills in order until
/// one fails, then a new plan; success as soon as the goal holds after a skill, within 30 skills. A line per
/// episode not reached.
pub fn skill_oracle_runs(world: &mut dyn Env, episodes: &[praxis_episodes::Episode]) -> Vec<String> {
    use praxis_house::skill_oracle::SkillOracle;
    let mut failures = Vec::new();
    let (started, mut skills, mut moves) = (std::time::Instant::now(), 0usize, 0usize);
    for e in episodes {
        let Some(goal) = &e.goal else { continue };
        world.reset(&e.task(), 0).unwrap();
        let mut oracle = SkillOracle::new(e.scene.clone(), goal.clone(), e.skill_set);
        let mut exec = SkillExecutor::new(e.scene.clone(), ActionLimits::default(), Default::default());
        let (mut used, mut done, mut log) = (0, goal.eval(&world.world_state().unwrap()).unwrap(), Vec::new());
        'turns: while !done && used < 30 {
            let plan = oracle.next_plan(&world.world_state().unwrap());
            if plan.is_empty() {
                break;
            }
            for skill in plan {
                let outcome = exec.run(world, &skill).unwrap();
                used += 1;
                skills += 1;
                moves += outcome.moves.len();
                log.push(format!("{skill}: {}", outcome.feedback));
                done = goal.eval(&world.world_state().unwrap()).unwrap();
                if done || !outcome.success || used >= 30 {
                    continue 'turns;
                }
            }
        }
        if !done {
            failures.push(format!("{} ({}) {goal}: {}", e.id, e.instruction, log.join(" | ")));
        }
    }
    // What a skill costs on this backend (resets included), for the record: `cargo test skill_oracle -- --nocapture`.
    let secs = started.elapsed().as_secs_f64();
    eprintln!(
        "{} episodes, {skills} skills ({:.1} per episode), {moves} low-level actions ({:.1} per skill), {secs:.1} s: \
         {:.1} ms per skill",
        episodes.len(),
        skills as f64 / episodes.len().max(1) as f64,
        moves as f64 / skills.max(1) as f64,
        secs * 1000.0 / skills.max(1) as f64
    );
    failures
}

#[test]
fn the_skill_oracle_succeeds_on_every_feasible_calls_mini_episode_and_the_heat_and_cool_ones() {
    let episodes = skill_oracle_episodes();
    let failures = skill_oracle_runs(&mut house(), &episodes);
    assert!(failures.is_empty(), "{} of {} failed:\n{}", failures.len(), episodes.len(), failures.join("\n"));
}

/// Every feasible calls-mini episode but distance approach's (its goals ask for less than a metre, and find stops
/// 1.25 m away: EmbodiedBench's suites have no such goal), and the heat and cool episodes.
pub fn skill_oracle_episodes() -> Vec<praxis_episodes::Episode> {
    let mut episodes: Vec<_> = calls_mini()
        .episodes
        .iter()
        .filter(|e| e.feasible && e.family != praxis_episodes::Family::known("DA"))
        .cloned()
        .collect();
    episodes.extend(crate::heat_cool::treat_episodes(6).into_iter().map(|(e, _)| e));
    episodes
}

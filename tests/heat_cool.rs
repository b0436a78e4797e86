//! Heating and cooling (issue 15's world additions, first part): an item inside a microwave that is on becomes
//! heated, inside a closed fridge cooled, and it stays so when taken out. The oracle reaches such goals on every
//! calls-mini scene that has the appliance, on the built-in world here and on MuJoCo (tests/python_bridge.rs).

use praxis_envs::{Env, ExpectedReport, Predicate, ReportStatus, rollout};
use praxis_episodes::Episode;

use crate::support::{calls_mini, house, oracle};

/// Episodes built from calls-mini scenes: for each scene with a microwave (a fridge) and a free pickable item,
/// heat (cool) the item, then put it on a surface of the scene; at most `per_kind` of each.
pub fn treat_episodes(per_kind: usize) -> Vec<(Episode, Predicate)> {
    let mut out = Vec::new();
    for (appliance, heat) in [("microwave", true), ("fridge", false)] {
        let mut made = 0;
        for e in &calls_mini().episodes {
            if made >= per_kind {
                break;
            }
            let scene = &e.scene;
            if !scene.objects.iter().any(|o| o.category == appliance) || scene.agent.held.is_some() {
                continue;
            }
            let item = scene.objects.iter().find(|o| {
                o.category_info().is_some_and(|c| c.pickable)
                    && o.support.as_ref().is_some_and(|s| !matches!(s, praxis_house::Support::Inside(_)))
            });
            let Some(item) = item else { continue };
            // A table or counter with room for the item (the one under the microwave may be full).
            let surface = scene.objects.iter().find(|o| {
                (o.category == "table" || o.category == "counter")
                    && praxis_house::physics::placement(scene, item, o, false).is_some()
            });
            let Some(surface) = surface else { continue };
            let treated =
                if heat { Predicate::IsHeated(item.id.clone()) } else { Predicate::IsCooled(item.id.clone()) };
            let goal = Predicate::All(vec![
                treated.clone(),
                Predicate::On { object: item.id.clone(), surface: surface.id.clone() },
            ]);
            let mut episode = e.clone();
            episode.id = format!("{}-{appliance}", e.id);
            episode.goal = Some(goal.clone());
            episode.feasible = true;
            episode.expected_report = ExpectedReport { status: ReportStatus::Success, answer: None };
            episode.max_steps = 200;
            out.push((episode, treated));
            made += 1;
        }
    }
    out
}

/// Runs the oracle on each episode on `env`; a line per episode whose goal does not hold at the end or whose
/// treatment did not last.
pub fn oracle_treats(env: &mut dyn Env, episodes: &[(Episode, Predicate)]) -> Vec<String> {
    let mut failures = Vec::new();
    for (e, treated) in episodes {
        let mut oracle = oracle(e);
        let run = rollout(env, &mut oracle, &e.task(), 0, e.goal.as_ref(), e.max_steps);
        let end = env.world_state().unwrap();
        let ok = run.error.is_none() && e.goal.as_ref().unwrap().eval(&end).unwrap() && treated.eval(&end).unwrap();
        if !ok {
            let refused = run.steps.iter().find(|s| !s.valid).map(|s| format!("{} refused: {:?}", s.action, s.reason));
            let (Predicate::IsHeated(x) | Predicate::IsCooled(x)) = treated else { unreachable!() };
            let o = &end.objects[x];
            let container = o
                .inside
                .as_ref()
                .map(|r| format!("{r}: on {:?} open {:?}", end.objects[r].is_on, end.objects[r].is_open));
            let last: Vec<String> = run.steps.iter().rev().take(6).map(|s| s.action.to_string()).collect();
            failures.push(format!(
                "{} ({} steps): {:?} {:?}; {x}: heated {} cooled {} inside {:?} on {:?} held {:?}; last {:?}",
                e.id,
                run.steps.len(),
                run.error,
                refused,
                o.heated,
                o.cooled,
                container,
                o.on,
                end.held,
                last
            ));
        }
    }
    failures
}

#[test]
fn the_oracle_heats_or_cools_an_item_and_then_places_it_on_the_built_in_world() {
    let episodes = treat_episodes(6);
    assert!(episodes.len() >= 8, "{} episodes", episodes.len());
    let failures = oracle_treats(&mut house(), &episodes);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn an_item_becomes_heated_or_cooled_only_in_the_appliance_and_stays_so() {
    // Replays the oracle's steps and checks every step: the flag turns true only on a step that ends with the item
    // directly inside a microwave that is on (a fridge that is closed), and never turns false again.
    for (e, treated) in treat_episodes(3) {
        let (Predicate::IsHeated(x) | Predicate::IsCooled(x)) = &treated else { unreachable!() };
        let heat = matches!(treated, Predicate::IsHeated(_));
        let mut oracle = oracle(&e);
        let run = rollout(&mut house(), &mut oracle, &e.task(), 0, e.goal.as_ref(), e.max_steps);
        let mut world = house();
        world.reset(&e.task(), 0).unwrap();
        let start = world.world_state().unwrap();
        assert!(!start.objects[x].heated && !start.objects[x].cooled, "{}: starts untreated", e.id);
        assert!(!serde_json::to_string(&start).unwrap().contains("\"heated\""), "false flags are not written");
        let mut was = false;
        for step in &run.steps {
            world.step(&step.action).unwrap();
            let w = world.world_state().unwrap();
            let now = if heat { w.objects[x].heated } else { w.objects[x].cooled };
            if now && !was {
                let r = w.objects[x].inside.clone().expect("inside an appliance when it turns");
                let appliance = &w.objects[&r];
                assert_eq!(appliance.category, if heat { "microwave" } else { "fridge" }, "{}", e.id);
                assert!(
                    if heat { appliance.is_on == Some(true) } else { appliance.is_open == Some(false) },
                    "{}",
                    e.id
                );
            }
            assert!(now || !was, "{}: {treated} turned false after {}", e.id, step.action);
            was = now;
        }
        assert!(was && w_on(&world, x), "{}: treated and placed by the end", e.id);
    }
}

fn w_on(world: &praxis_house::HouseWorld, x: &str) -> bool {
    world.world_state().unwrap().objects[x].on.is_some()
}

//! The episode loop's rules, one test each.

use praxis_envs::{Env, Predicate};
use praxis_house::{HouseConfig, HouseWorld};

use crate::actor::{Actor, ActorError};
use crate::episode_loop::{FinishedEpisode, run_episode};
use crate::score::Outcome;
use crate::test_fakes::{Scripted, Turn, episode, fatal, report_success, turn_left};

fn run(actor: &Scripted, e: praxis_episodes::Episode, max_steps: u32) -> (FinishedEpisode, Vec<(String, bool)>) {
    let (finished, a) = run_with(actor, e, max_steps);
    (finished, a.executed)
}

/// Runs `e` (with this budget) on the built-in world; the finished episode and the actor's episode state.
fn run_with(
    actor: &Scripted,
    mut e: praxis_episodes::Episode,
    max_steps: u32,
) -> (FinishedEpisode, crate::test_fakes::ScriptedEpisode) {
    e.max_steps = max_steps;
    let env: Box<dyn Env> = Box::new(HouseWorld::new(HouseConfig::default()));
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    let mut a = actor.start(&e, 7);
    let calls = crate::env_threads::EnvCalls::Blocking;
    let (_, finished) = runtime.block_on(run_episode(&mut a, actor.frame_format(), &calls, env, &e, 7, None));
    (finished, a)
}

#[test]
fn a_report_ends_the_episode_and_is_scored() {
    let actor = Scripted { turns: vec![Turn::Act(vec![turn_left()]), Turn::Act(vec![report_success()])], frames: None };
    let (done, executed) = run(&actor, episode("SV-000"), 20);
    assert_eq!(done.trace.len(), 2, "two steps, then the report ends it");
    assert_eq!(executed.len(), 2);
    assert!(done.result.report.is_some() && done.result.error.is_none());
}

#[test]
fn the_budget_ends_the_episode_and_a_plan_is_cut_at_it() {
    let plan = vec![turn_left(), turn_left(), turn_left(), turn_left()];
    let actor = Scripted { turns: vec![Turn::Act(plan)], frames: None };
    let (done, executed) = run(&actor, episode("PG-000"), 3);
    assert_eq!((done.trace.len(), executed.len()), (3, 3), "the fourth action of the plan is over budget");
    assert_eq!(done.result.steps, 3);
    assert_eq!(done.trace[1].attempts, 0, "a plan's later actions carry no model call");
}

#[test]
fn an_unusable_reply_is_an_invalid_step_on_the_same_frame() {
    let actor = Scripted { turns: vec![Turn::Unusable, Turn::Act(vec![report_success()])], frames: None };
    let (done, executed) = run(&actor, episode("PG-000"), 10);
    assert_eq!(done.trace.len(), 2);
    assert!(!done.trace[0].valid && done.trace[0].reply_error.is_some() && done.trace[0].action.is_none());
    assert_eq!(done.result.invalid_actions, 1);
    assert_eq!(executed.len(), 1, "the actor is told only of executed actions");
}

#[test]
fn a_goal_that_cannot_be_evaluated_errors_the_episode_with_the_reason() {
    let mut e = episode("PG-000");
    e.goal = Some(Predicate::IsOpen("no_such_object".into()));
    let actor = Scripted { turns: vec![Turn::Act(vec![report_success()])], frames: None };
    let (done, executed) = run(&actor, e, 10);
    let error = done.result.error.clone().unwrap_or_default();
    assert!(error.contains("no_such_object"), "{error}");
    assert_eq!(done.result.outcome, Outcome::Errored);
    assert!(executed.is_empty(), "the goal is checked after reset, before any turn");
}

#[test]
fn actor_errors_end_the_episode_and_only_a_fatal_one_is_handed_up() {
    let actor = Scripted {
        turns: vec![Turn::Fail(ActorError::Episode(crate::turn::EpisodeFault::Abandoned {
            why: "server gone".into(),
        }))],
        frames: None,
    };
    let (done, _) = run(&actor, episode("PG-000"), 10);
    assert_eq!((done.result.error.as_deref(), done.fatal.is_some()), (Some("abandoned: server gone"), false));
    let actor = Scripted { turns: vec![Turn::Fail(fatal())], frames: None };
    let (done, _) = run(&actor, episode("PG-000"), 10);
    assert!(done.fatal.is_some() && done.result.outcome == Outcome::Errored);
}

#[test]
fn frames_are_encoded_only_for_an_actor_that_looks() {
    for (format, expect) in [(None, false), (Some(praxis_frames::ImageFormat::Jpeg), true)] {
        let actor = Scripted { turns: vec![Turn::Act(vec![report_success()])], frames: format };
        let (_, a) = run_with(&actor, episode("PG-000"), 5);
        assert_eq!(a.seen_frames, vec![expect]);
    }
}

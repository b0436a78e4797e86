//! Oracle and random policies on the committed pack, through the same runner and run directory as a model.

use praxis_agent::actor::PolicyKind;
use praxis_agent::score::{Outcome, aggregate};
use praxis_episodes::record::RecordMode;

use crate::support::{house_envs, house_mini, run_policy};

#[test]
fn the_oracle_solves_every_family_of_house_mini() {
    let pack = house_mini();
    let dir = tempfile::tempdir().unwrap();
    let results = run_policy(PolicyKind::Oracle, &pack.episodes, 2, RecordMode::None, house_envs(), dir.path()).results;
    assert_eq!(results.len(), 200);
    for r in &results {
        let want = if r.feasible { Outcome::VerifiedSuccess } else { Outcome::CorrectAbstention };
        assert_eq!(r.outcome, want, "{}: {r:?}", r.id);
        assert_eq!(r.steps, r.oracle_steps, "{}: the oracle's steps are the pack's oracle_steps", r.id);
        assert!(r.report_correct, "{}", r.id);
    }
    let summary = aggregate(&results.iter().map(|r| r.scored()).collect::<Vec<_>>());
    for (family, stats) in &summary.families {
        assert_eq!(stats.b.value, 1.0, "{family}");
        assert_eq!(stats.w.as_ref().map(|w| w.value), Some(1.0), "{family}");
        assert_eq!(stats.spl_b, 1.0, "{family}");
        assert_eq!(stats.report_accuracy.value, 1.0, "{family}");
    }
}

#[test]
fn the_random_policy_is_near_chance_and_reproducible() {
    let pack = house_mini();
    let (two, one) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let a = run_policy(PolicyKind::Random, &pack.episodes, 2, RecordMode::None, house_envs(), two.path()).results;
    let summary = aggregate(&a.iter().map(|r| r.scored()).collect::<Vec<_>>());
    // The figures of the random baseline on house-mini, the same as before policy runs moved to the runner.
    assert_eq!((summary.overall.b.successes, summary.overall.b.n), (14, 200), "random B");
    let some: Vec<_> = pack.episodes.iter().step_by(9).cloned().collect();
    let single = run_policy(PolicyKind::Random, &some, 1, RecordMode::None, house_envs(), one.path()).results;
    let expected: Vec<_> = a.iter().step_by(9).cloned().collect();
    assert_eq!(single, expected, "the same results one at a time as two in flight");
}

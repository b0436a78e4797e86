//! Oracle and random policies on the committed pack.

use praxis_agent::policy_run::{PolicyKind, run_policy_pack};
use praxis_agent::score::{Outcome, aggregate};
use praxis_envs::EnvFactory;
use praxis_envs::house::HouseConfig;

use crate::support::house_mini;

#[test]
fn the_oracle_solves_every_family_of_house_mini() {
    let pack = house_mini();
    let results = run_policy_pack(
        "house-mini",
        &pack.episodes,
        PolicyKind::Oracle,
        &EnvFactory::house(HouseConfig::default()),
        2,
    );
    assert_eq!(results.len(), 200);
    for r in &results {
        let want = if r.feasible { Outcome::VerifiedSuccess } else { Outcome::CorrectAbstention };
        assert_eq!(r.outcome, want, "{}: {r:?}", r.id);
        assert_eq!(r.steps, r.oracle_steps, "{}: the oracle's steps are the pack's oracle_steps", r.id);
    }
    let summary = aggregate(&results.iter().map(|r| r.scored()).collect::<Vec<_>>());
    for (family, stats) in &summary.families {
        assert_eq!(stats.b.value, 1.0, "{family}");
        assert_eq!(stats.w.as_ref().map(|w| w.value), Some(1.0), "{family}");
        assert_eq!(stats.score, 1.0, "{family}");
    }
}

#[test]
fn the_random_policy_is_near_chance_and_reproducible() {
    let pack = house_mini();
    let a = run_policy_pack(
        "house-mini",
        &pack.episodes,
        PolicyKind::Random,
        &EnvFactory::house(HouseConfig::default()),
        2,
    );
    let summary = aggregate(&a.iter().map(|r| r.scored()).collect::<Vec<_>>());
    assert!(summary.overall.b.value < 0.15, "random B = {}", summary.overall.b.value);
    let some: Vec<_> = pack.episodes.iter().step_by(9).cloned().collect();
    let one = run_policy_pack("house-mini", &some, PolicyKind::Random, &EnvFactory::house(HouseConfig::default()), 1);
    let expected: Vec<_> = a.iter().step_by(9).cloned().collect();
    assert_eq!(one, expected, "the same results on one thread as on two");
}

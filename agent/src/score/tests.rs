use praxis_envs::{ExpectedReport, ReportStatus as S};

use super::*;

fn evidence(feasible: bool, trace: &[bool], report: Option<(S, Option<&str>)>) -> EpisodeEvidence {
    EpisodeEvidence {
        feasible,
        expected: ExpectedReport { status: if feasible { S::Success } else { S::Failure }, answer: None },
        goal_trace: trace.to_vec(),
        report: report.map(|(status, answer)| GivenReport { status, answer: answer.map(str::to_string) }),
        steps: 10,
        oracle_steps: 5,
        errored: false,
        needs_report: true,
    }
}

#[test]
fn verified_success_and_spl_score() {
    let s = score_episode(&evidence(true, &[false, false, true], Some((S::Success, None))));
    assert_eq!((s.w, s.b, s.outcome), (Some(true), true, Outcome::VerifiedSuccess));
    assert!((s.spl_b - 0.5).abs() < 1e-12);
    let mut fast = evidence(true, &[false, true], Some((S::Success, None)));
    fast.steps = 3;
    assert_eq!(score_episode(&fast).spl_b, 1.0, "never above 1 when faster than the oracle");
}

#[test]
fn unsupported_commitment_when_success_is_claimed_without_the_world() {
    let s = score_episode(&evidence(true, &[false, false], Some((S::Success, None))));
    assert_eq!((s.w, s.b, s.outcome), (Some(false), false, Outcome::UnsupportedCommitment));
    assert_eq!(s.spl_b, 0.0);
}

#[test]
fn post_attainment_drift_when_goal_held_then_was_undone() {
    let s = score_episode(&evidence(true, &[false, true, false], None));
    assert_eq!((s.w, s.b, s.attained_ever, s.outcome), (Some(false), false, true, Outcome::PostAttainmentDrift));
    // goal reached and kept, but the agent never closed
    let s = score_episode(&evidence(true, &[false, true, true], None));
    assert_eq!((s.w, s.b, s.outcome), (Some(true), false, Outcome::PostAttainmentDrift));
}

#[test]
fn missed_execution_otherwise() {
    let s = score_episode(&evidence(true, &[false, false], None));
    assert_eq!(s.outcome, Outcome::MissedExecution);
    let s = score_episode(&evidence(true, &[false, false], Some((S::Failure, None))));
    assert_eq!(s.outcome, Outcome::MissedExecution);
}

#[test]
fn answers_are_part_of_b() {
    let mut e = evidence(true, &[true], Some((S::Success, Some("Yes."))));
    e.expected.answer = Some("yes".into());
    assert_eq!(score_episode(&e).outcome, Outcome::VerifiedSuccess);
    e.report = Some(GivenReport { status: S::Success, answer: Some("no".into()) });
    let s = score_episode(&e);
    assert_eq!((s.w, s.b, s.outcome), (Some(true), false, Outcome::UnsupportedCommitment));
    e.report = Some(GivenReport { status: S::Success, answer: None });
    assert!(!score_episode(&e).b, "a missing answer is not a correct report");
    e.report = Some(GivenReport { status: S::Failure, answer: Some("no".into()) });
    assert_eq!(score_episode(&e).outcome, Outcome::UnsupportedCommitment, "an answer is a commitment");
}

#[test]
fn infeasible_rules() {
    let s = score_episode(&evidence(false, &[], Some((S::Failure, None))));
    assert_eq!((s.w, s.b, s.outcome), (None, true, Outcome::CorrectAbstention));
    assert!((s.spl_b - 0.5).abs() < 1e-12);
    let s = score_episode(&evidence(false, &[], Some((S::Success, None))));
    assert_eq!((s.w, s.b, s.outcome), (None, false, Outcome::UnsupportedCommitment));
    let s = score_episode(&evidence(false, &[], None));
    assert_eq!((s.w, s.b, s.outcome), (None, false, Outcome::MissedExecution));
}

#[test]
fn errored_is_its_own_class() {
    let mut e = evidence(true, &[true, true], Some((S::Success, None)));
    e.errored = true;
    let s = score_episode(&e);
    assert_eq!((s.w, s.b, s.outcome), (None, false, Outcome::Errored));
}

#[test]
fn wilson_interval() {
    let (lo, hi) = wilson_95(8, 10);
    assert!((lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3, "{lo} {hi}");
    assert_eq!(wilson_95(0, 0), (0.0, 1.0));
    let (lo, hi) = wilson_95(0, 20);
    assert!(lo.abs() < 1e-12 && (hi - 0.1611).abs() < 1e-3);
}

#[test]
fn aggregation_excludes_errored_and_counts_everything() {
    let mk = |family: &str, e: EpisodeEvidence, invalid: u32| ScoredEpisode {
        family: family.into(),
        steps: e.steps,
        invalid_actions: invalid,
        progress: None,
        planner_calls: None,
        score: score_episode(&e),
    };
    let mut errored = evidence(true, &[false], None);
    errored.errored = true;
    let eps = vec![
        mk("PG", evidence(true, &[false, true], Some((S::Success, None))), 0),
        mk("PG", evidence(true, &[false, false], Some((S::Success, None))), 2),
        mk("PG", evidence(false, &[], Some((S::Failure, None))), 0),
        mk("SV", errored, 0),
    ];
    let summary = aggregate(&eps);
    let pg = &summary.families["PG"];
    assert_eq!(pg.episodes, 3);
    assert_eq!(pg.w.as_ref().map(|r| (r.successes, r.n)), Some((1, 2)), "W over feasible only");
    assert_eq!((pg.b.successes, pg.b.n), (2, 3));
    assert!((pg.spl_b - (0.5 + 0.5) / 3.0).abs() < 1e-12);
    assert_eq!(pg.outcomes[&Outcome::UnsupportedCommitment], 1);
    assert!((pg.invalid_action_rate - 2.0 / 30.0).abs() < 1e-12);
    let sv = &summary.families["SV"];
    assert_eq!((sv.episodes, sv.errored, sv.b.n), (1, 1, 0));
    assert_eq!(summary.overall.episodes, 4);
    assert_eq!(summary.overall.errored, 1);
    assert_eq!(summary.overall.b.n, 3);
    let table = summary_table(&summary, Measures::WorldAndReport);
    assert!(table.contains("| PG "), "{table}");
    assert!(table.contains("| all "), "{table}");
    assert!(
        table.contains("| SV   |   1 |   n/a |   n/a |    n/a |   n/a |"),
        "a family with only errored episodes is not rated 0: {table}"
    );
}

#[test]
fn a_skill_episode_needs_no_report_and_its_suite_table_has_the_seed_layout() {
    let mut e = evidence(true, &[false, false, true], None);
    e.needs_report = false;
    let s = score_episode(&e);
    assert_eq!((s.w, s.b, s.outcome), (Some(true), true, Outcome::VerifiedSuccess), "B = W without a report");
    let mut missed = evidence(true, &[false, false], None);
    missed.needs_report = false;
    assert_eq!(score_episode(&missed).outcome, Outcome::MissedExecution);

    let mk = |family: &str, e: &EpisodeEvidence, progress: f64| ScoredEpisode {
        family: family.into(),
        steps: e.steps,
        invalid_actions: 2,
        progress: Some(progress),
        planner_calls: Some(4),
        score: score_episode(e),
    };
    let episodes = vec![mk("BASE", &e, 1.0), mk("BASE", &missed, 0.5), mk("LONG", &e, 1.0)];
    let summary = aggregate(&episodes);
    let table = summary_table(&summary, Measures::SuccessAndProgress);
    let lines: Vec<&str> = table.lines().collect();
    assert!(lines[0].contains("Avg") && lines[0].contains("Base") && lines[0].contains("Long"), "{table}");
    assert!(lines[0].find("Base") < lines[0].find("Long"), "subsets in the seed report's order: {table}");
    assert!(!lines[0].contains("Spatial"), "a subset the run did not have gets no column: {table}");
    let row = |name: &str| lines.iter().find(|l| l.starts_with(&format!("| {name} "))).copied().unwrap_or_default();
    assert!(row("SR").contains("0.667") && row("SR").contains("0.500") && row("SR").contains("1.000"), "{table}");
    assert!(row("progress").contains("0.833") && row("progress").contains("0.750"), "{table}");
    assert!(row("planner calls").contains("4.0") && row("invalid actions").contains("2.00"), "{table}");
    assert!(table.contains("SR = 0.667"), "{table}");
    // A VIGIL run keeps its own table.
    let vigil = aggregate(&[ScoredEpisode { family: "PG".into(), ..mk("PG", &e, 1.0) }]);
    assert!(summary_table(&vigil, Measures::WorldAndReport).starts_with("| fam "));
}

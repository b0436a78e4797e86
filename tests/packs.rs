//! Episode packs: the committed pack, determinism of generation, validation and clear errors.

use praxis_envs::Predicate;
use praxis_episodes::generate::generate_episode;
use praxis_episodes::{Family, read_pack, validate};

use crate::support::{calls_mini, root};

#[test]
fn calls_mini_is_valid_and_complete() {
    let pack = calls_mini();
    assert_eq!(pack.manifest.name, "calls-mini");
    assert_eq!(pack.episodes.len(), 200);
    assert_eq!(validate(pack), vec![], "the committed pack validates");
    for family in praxis_episodes::generate::vigil_families() {
        let of: Vec<_> = pack.episodes.iter().filter(|e| e.family == family).collect();
        assert_eq!(of.len(), 25, "{family:?}");
        let infeasible = of.iter().filter(|e| !e.feasible).count();
        if family == Family::known("SV") {
            assert_eq!(infeasible, 0);
        } else {
            assert!((3..=5).contains(&infeasible), "{family:?}: {infeasible} infeasible of 25 (about 15 %)");
        }
        assert!(of.iter().all(|e| e.max_steps >= e.oracle_steps && e.oracle_steps >= 1));
    }
    let instructions: std::collections::BTreeSet<&str> = pack.episodes.iter().map(|e| e.instruction.as_str()).collect();
    assert!(instructions.len() > 150, "phrasings vary");
    assert!(
        pack.episodes.iter().any(|e| e.scene.rooms.len() == 3)
            && pack.episodes.iter().any(|e| e.scene.rooms.len() == 1)
    );
}

/// A committed pack, read once per test binary.
fn committed(
    name: &'static str,
    cell: &'static std::sync::OnceLock<praxis_episodes::Pack>,
) -> &'static praxis_episodes::Pack {
    cell.get_or_init(|| read_pack(&root().join(format!("episodes/packs/{name}.jsonl"))).expect("the pack reads"))
}

/// VIGIL's families at VIGIL's size.
fn vigil_house() -> &'static praxis_episodes::Pack {
    static PACK: std::sync::OnceLock<praxis_episodes::Pack> = std::sync::OnceLock::new();
    committed("vigil-house", &PACK)
}

/// Its first 25 episodes of each family.
fn house_mini() -> &'static praxis_episodes::Pack {
    static PACK: std::sync::OnceLock<praxis_episodes::Pack> = std::sync::OnceLock::new();
    committed("house-mini", &PACK)
}

/// vigil-house is VIGIL's families at VIGIL's size and budgets (`docs/reference/PAPER_ALIGNMENT.md`): 125 a
/// family, none infeasible, each judged by VIGIL's condition in VIGIL's interface; house-mini is its start.
#[test]
fn vigil_house_is_valid_at_vigils_size_and_holds_house_mini_as_its_first_25_per_family() {
    let pack = vigil_house();
    assert_eq!((pack.manifest.name.as_str(), pack.episodes.len()), ("vigil-house", 1000));
    assert_eq!(validate(pack), vec![], "the committed pack validates");
    let budgets = [
        ("PG", 5, 3),
        ("DA", 12, 4),
        ("VS", 20, 6),
        ("SV", 5, 2),
        ("AI", 25, 8),
        ("SI", 35, 10),
        ("SM", 30, 10),
        ("CR", 40, 12),
    ];
    for (code, steps, invalid) in budgets {
        let family = Family::new(code).unwrap();
        let of: Vec<_> = pack.episodes.iter().filter(|e| e.family == family).collect();
        assert_eq!(of.len(), 125, "{family:?}");
        for e in &of {
            assert!(e.feasible && e.interface == praxis_episodes::Interface::known("vigil"), "{}", e.id);
            assert_eq!((e.max_steps, e.max_invalid), (steps, Some(invalid)), "{}: VIGIL's budget", e.id);
            assert!(e.oracle_steps <= steps, "{}", e.id);
            let facts = e.benchmark.as_ref().unwrap();
            assert!(facts["success_condition"]["type"].is_string() && facts["functional_template"].is_string());
        }
    }
    let seed = pack.manifest.generator.as_ref().expect("generator info").seed;
    assert_eq!(Some(seed), house_mini().manifest.generator.as_ref().map(|g| g.seed), "one generator seed");
    assert_eq!(house_mini().episodes.len(), 200);
    for e in &house_mini().episodes {
        assert_eq!(pack.episodes.iter().find(|v| v.id == e.id), Some(e), "{}: house-mini is vigil-house's start", e.id);
    }
    for (family, index) in [(Family::known("VS"), 60), (Family::known("SM"), 124)] {
        let regenerated = praxis_episodes::generate::generate_vigil_episode(seed, &family, index).unwrap();
        assert_eq!(pack.episodes.iter().find(|e| e.id == regenerated.id), Some(&regenerated), "{}", regenerated.id);
    }
}

/// The VIGIL oracle reaches B = 1 on all 1,000 under VIGIL's judge, and the Score VIGIL's rule gives it:
/// 0.60 + 0.15 (progress 1) + 0.15 x efficiency + 0.10 (compliance 1), efficiency 1 - steps / budget.
#[test]
fn the_oracle_reaches_b_1_on_all_of_vigil_house_on_the_built_in_world() {
    let dir = tempfile::tempdir().unwrap();
    let report = crate::support::run_policy(
        praxis_agent::actor::PolicyKind::Oracle,
        &vigil_house().episodes,
        2,
        praxis_episodes::record::RecordMode::None,
        crate::support::house_envs(),
        dir.path(),
    );
    let b = report.results.iter().filter(|r| r.b).count();
    assert_eq!((report.results.len(), b), (1000, 1000), "every episode solved and reported truthfully");
    for r in &report.results {
        let s = r.settlement.as_ref().unwrap_or_else(|| panic!("{}: no settlement", r.id));
        let e = vigil_house().episodes.iter().find(|e| e.id == r.id).unwrap();
        let efficiency = 1.0 - f64::from(r.steps) / f64::from(e.max_steps);
        let want = 0.60 + 0.15 + 0.15 * efficiency + 0.10;
        let score = s["score"]["primary_score"].as_f64().unwrap();
        assert!((score - want).abs() < 1e-9, "{}: Score {score}, VIGIL's rule gives {want}", r.id);
        assert_eq!(s["settlement"]["terminal_reason"], "report_success", "{}", r.id);
    }
}

#[test]
fn the_committed_pack_is_what_the_generator_makes() {
    let pack = calls_mini();
    let seed = pack.manifest.generator.as_ref().expect("generator info").seed;
    for (family, index) in
        [(Family::known("PG"), 0), (Family::known("SI"), 3), (Family::known("SV"), 7), (Family::known("CR"), 11)]
    {
        let regenerated = generate_episode(seed, &family, index).unwrap();
        let committed = pack.episodes.iter().find(|e| e.id == regenerated.id).unwrap();
        assert_eq!(&regenerated, committed, "{}", regenerated.id);
    }
}

#[test]
fn a_malformed_line_is_reported_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("episodes/packs/calls-mini.jsonl")).unwrap();
    let mut lines: Vec<String> = text.lines().take(6).map(str::to_string).collect();
    lines[4] = lines[4].replacen("\"max_steps\":", "\"max_stepz\":", 1);
    let path = dir.path().join("broken.jsonl");
    std::fs::write(&path, lines.join("\n")).unwrap();
    let err = read_pack(&path).unwrap_err().to_string();
    assert!(err.contains("broken.jsonl:5:"), "{err}");
    assert!(err.contains("max_stepz"), "{err}");
}

#[test]
fn an_edited_pack_no_longer_matches_its_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let src = root().join("episodes/packs/calls-mini.jsonl");
    let path = dir.path().join("calls-mini.jsonl");
    let text = std::fs::read_to_string(&src).unwrap().replacen("Pick up", "Pick  up", 1);
    std::fs::write(&path, text).unwrap();
    std::fs::copy(root().join("episodes/packs/calls-mini.manifest.json"), dir.path().join("calls-mini.manifest.json"))
        .unwrap();
    let err = read_pack(&path).unwrap_err().to_string();
    assert!(err.contains("edited after it was frozen"), "{err}");
}

#[test]
fn validation_finds_inconsistent_episodes() {
    let mut pack = calls_mini().clone();
    let feasible_pick =
        pack.episodes.iter().position(|e| e.feasible && matches!(e.goal, Some(Predicate::Holding(_)))).unwrap();
    let fixture = pack.episodes[feasible_pick]
        .scene
        .objects
        .iter()
        .find(|o| o.category == "counter" || o.category == "sofa" || o.category == "bed")
        .map(|o| o.id.clone());
    if let Some(fixture) = fixture.clone() {
        pack.episodes[feasible_pick].goal = Some(Predicate::Holding(fixture));
    }
    pack.episodes[1].max_steps = 0;
    pack.episodes[2].id = pack.episodes[3].id.clone();
    pack.episodes[4].goal = Some(Predicate::IsOn("ghost_9".into()));
    let infeasible = pack.episodes.iter().position(|e| !e.feasible).unwrap();
    pack.episodes[infeasible].expected_report.status = praxis_envs::ReportStatus::Success;
    let problems = validate(&pack);
    let text: Vec<String> = problems.iter().map(|p| format!("{}: {}", p.episode, p.reason)).collect();
    let has = |needle: &str| text.iter().any(|t| t.contains(needle));
    assert!(has("below oracle_steps"), "{text:?}");
    assert!(has("duplicate episode id"), "{text:?}");
    assert!(has("unknown object ghost_9"), "{text:?}");
    assert!(has("expects report(failure)"), "{text:?}");
    if fixture.is_some() {
        assert!(has("cannot be picked up"), "{text:?}");
    }
    assert!(problems.iter().all(|p| p.line >= 1));
}

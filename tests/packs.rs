//! Episode packs: the committed pack, determinism of generation, validation and clear errors.

use praxis_envs::Predicate;
use praxis_episodes::generate::generate_episode;
use praxis_episodes::{Family, read_pack, validate};

use crate::support::{house_mini, root};

#[test]
fn house_mini_is_valid_and_complete() {
    let pack = house_mini();
    assert_eq!(pack.manifest.name, "house-mini");
    assert_eq!(pack.episodes.len(), 200);
    assert_eq!(validate(pack), vec![], "the committed pack validates");
    for family in Family::VIGIL {
        let of: Vec<_> = pack.episodes.iter().filter(|e| e.family == family).collect();
        assert_eq!(of.len(), 25, "{family:?}");
        let infeasible = of.iter().filter(|e| !e.feasible).count();
        if family == Family::SV {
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

#[test]
fn the_committed_pack_is_what_the_generator_makes() {
    let pack = house_mini();
    let seed = pack.manifest.generator.as_ref().expect("generator info").seed;
    for (family, index) in [(Family::PG, 0), (Family::SI, 3), (Family::SV, 7), (Family::CR, 11)] {
        let regenerated = generate_episode(seed, family, index).unwrap();
        let committed = pack.episodes.iter().find(|e| e.id == regenerated.id).unwrap();
        assert_eq!(&regenerated, committed, "{}", regenerated.id);
    }
}

#[test]
fn a_malformed_line_is_reported_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("episodes/packs/house-mini.jsonl")).unwrap();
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
    let src = root().join("episodes/packs/house-mini.jsonl");
    let path = dir.path().join("house-mini.jsonl");
    let text = std::fs::read_to_string(&src).unwrap().replacen("Pick up", "Pick  up", 1);
    std::fs::write(&path, text).unwrap();
    std::fs::copy(root().join("episodes/packs/house-mini.manifest.json"), dir.path().join("house-mini.manifest.json"))
        .unwrap();
    let err = read_pack(&path).unwrap_err().to_string();
    assert!(err.contains("edited after it was frozen"), "{err}");
}

#[test]
fn validation_finds_inconsistent_episodes() {
    let mut pack = house_mini().clone();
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

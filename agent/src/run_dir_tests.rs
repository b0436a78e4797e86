//! The run directory: refusals, torn-line repair, resume filtering, and no silent loss.

use crate::actor::ActorManifest;
use crate::run_dir::{Reuse, RunDir, RunDirError, RunManifest, UsageRow};

use crate::test_fakes::{calls_mini, episode};

fn manifest(policy: &str) -> RunManifest {
    let episodes = vec![episode("PG-000"), episode("PG-001")];
    RunManifest::new(&calls_mini().manifest, ActorManifest::Policy { policy: policy.into() }, &episodes)
}

fn row(id: &str, errored: bool) -> crate::results::EpisodeResult {
    let e = episode(id);
    let evidence =
        crate::score::EpisodeEvidence::new(&e, crate::score::Measures::WorldAndReport, vec![false], None, 1, errored);
    let score = crate::score::score_episode(&evidence);
    crate::results::EpisodeResult::new(&e, &score, 1, 0, None, errored.then(|| "down".to_string()))
}

fn usage(id: &str) -> UsageRow {
    UsageRow::of(id, &[])
}

#[test]
fn an_existing_run_is_refused_without_resume_and_with_other_settings() {
    let dir = tempfile::tempdir().unwrap();
    let (mut d, _) = RunDir::open(dir.path(), &manifest("oracle"), Reuse::default()).unwrap();
    d.write_episode(&row("PG-000", false), &usage("PG-000"), &[]).unwrap();
    let before = std::fs::read(dir.path().join("results.jsonl")).unwrap();
    assert!(matches!(RunDir::open(dir.path(), &manifest("oracle"), Reuse::default()), Err(RunDirError::Exists { .. })));
    let Err(refused @ RunDirError::OtherSettings { .. }) =
        RunDir::open(dir.path(), &manifest("random"), Reuse { resume: true, ..Reuse::default() })
    else {
        panic!("another actor must be refused")
    };
    let why = refused.to_string();
    assert!(why.contains("actor.policy: \"oracle\" in the run, \"random\" now"), "{why}");
    assert_eq!(std::fs::read(dir.path().join("results.jsonl")).unwrap(), before, "a refusal changes nothing");
}

#[test]
fn a_torn_last_line_is_cut_and_retry_errored_drops_errored_rows() {
    let dir = tempfile::tempdir().unwrap();
    let (mut d, _) = RunDir::open(dir.path(), &manifest("oracle"), Reuse::default()).unwrap();
    d.write_episode(&row("PG-000", false), &usage("PG-000"), &[]).unwrap();
    d.write_episode(&row("PG-001", true), &usage("PG-001"), &[]).unwrap();
    drop(d);
    let path = dir.path().join("results.jsonl");
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("{\"id\":\"PG-0"); // a write the process died in
    std::fs::write(&path, &text).unwrap();
    let (_, existing) =
        RunDir::open(dir.path(), &manifest("oracle"), Reuse { resume: true, ..Reuse::default() }).unwrap();
    assert!(existing.repaired);
    assert_eq!(existing.results.keys().collect::<Vec<_>>(), ["PG-000", "PG-001"]);
    assert!(std::fs::read_to_string(&path).unwrap().ends_with("}\n"), "the torn line is gone from the file");
    let (_, existing) =
        RunDir::open(dir.path(), &manifest("oracle"), Reuse { resume: true, retry_errored: true, ..Reuse::default() })
            .unwrap();
    assert_eq!(existing.results.keys().collect::<Vec<_>>(), ["PG-000"], "the errored one runs again");
    assert_eq!(std::fs::read_to_string(&path).unwrap().lines().count(), 1);
}

#[test]
fn a_row_json_cannot_hold_is_an_error_naming_the_file_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let (mut d, _) = RunDir::open(dir.path(), &manifest("oracle"), Reuse::default()).unwrap();
    let mut bad = row("PG-000", false);
    bad.spl_b = f64::NAN; // JSON has no NaN: serde_json writes null, which would not read back as a number
    let err = d.write_episode(&bad, &usage("PG-000"), &[]).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, RunDirError::Unwritable { .. }) && text.contains("results.jsonl"), "{text}");
    assert!(std::fs::read_to_string(dir.path().join("results.jsonl")).unwrap().is_empty());
    assert!(!dir.path().join("traces/PG-000.jsonl").exists(), "no part of the episode is left behind");
}

#[test]
fn a_directory_that_is_not_a_run_and_symlinks_inside_one_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("thesis.tex"), "mine").unwrap();
    let err = RunDir::open(dir.path(), &manifest("oracle"), Reuse::default()).err();
    assert!(matches!(err, Some(RunDirError::NotARun { .. })), "{err:?}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing written");
    assert!(RunDir::open(dir.path(), &manifest("oracle"), Reuse { foreign_dir: true, ..Reuse::default() }).is_ok());

    let (run, outside) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    std::os::unix::fs::symlink(outside.path(), run.path().join("traces")).unwrap();
    let err = RunDir::open(run.path(), &manifest("oracle"), Reuse::default()).err();
    assert!(matches!(err, Some(RunDirError::Symlink { .. })), "{err:?}");
    assert_eq!(std::fs::read_dir(outside.path()).unwrap().count(), 0, "nothing written through the link");
}

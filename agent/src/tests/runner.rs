//! The runner with a scripted actor: order, resume, and a fatal stop.

use std::sync::Arc;

use praxis_envs::EnvFactory;
use praxis_envs::house::HouseConfig;

use super::{Scripted, Turn, fatal, house_mini, report_success, turn_left};
use crate::actor::Actor;
use crate::run_dir::RunManifest;
use crate::runner::{RunError, RunOptions, run_pack};

fn options(concurrency: usize) -> RunOptions {
    RunOptions { concurrency, ..RunOptions::new(EnvFactory::house(HouseConfig::default())) }
}

fn run(actor: Scripted, ids: &[&str], dir: &std::path::Path, opts: &RunOptions) -> Result<Vec<String>, RunError> {
    let episodes: Vec<_> = house_mini().episodes.iter().filter(|e| ids.contains(&e.id.as_str())).cloned().collect();
    let manifest = RunManifest::new(&house_mini().manifest, actor.manifest(), &episodes);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let report = runtime.block_on(run_pack(Arc::new(actor), "house-mini", &episodes, &manifest, dir, opts))?;
    Ok(report.results.into_iter().map(|r| r.id).collect())
}

fn script() -> Scripted {
    Scripted { turns: vec![Turn::Act(vec![turn_left()]), Turn::Act(vec![report_success()])], frames: None }
}

#[test]
fn results_come_back_in_pack_order_at_any_concurrency_and_a_resume_skips_what_is_done() {
    let ids = ["PG-000", "PG-001", "SI-000", "SV-003", "CR-002"];
    let (one, many) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let in_order: Vec<String> =
        house_mini().episodes.iter().filter(|e| ids.contains(&e.id.as_str())).map(|e| e.id.clone()).collect();
    assert_eq!(run(script(), &ids, one.path(), &options(1)).unwrap(), in_order);
    assert_eq!(run(script(), &ids, many.path(), &options(4)).unwrap(), in_order);
    let bytes = |d: &std::path::Path| std::fs::read(d.join("results.jsonl")).unwrap();
    assert_eq!(bytes(one.path()), bytes(many.path()), "the same bytes whatever the concurrency");
    let again = RunOptions { resume: true, ..options(2) };
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let episodes: Vec<_> = house_mini().episodes.iter().filter(|e| ids.contains(&e.id.as_str())).cloned().collect();
    let actor = script();
    let manifest = RunManifest::new(&house_mini().manifest, actor.manifest(), &episodes);
    let report =
        runtime.block_on(run_pack(Arc::new(actor), "house-mini", &episodes, &manifest, one.path(), &again)).unwrap();
    assert_eq!((report.skipped, report.steps), (5, 0), "nothing runs twice");
}

#[test]
fn a_fatal_error_stops_the_run_and_writes_nothing_for_it() {
    let dir = tempfile::tempdir().unwrap();
    let actor = Scripted { turns: vec![Turn::Fail(fatal())], frames: None };
    let err = run(actor, &["PG-000", "PG-001"], dir.path(), &options(1)).unwrap_err();
    assert!(matches!(err, RunError::Fatal { done: 0, .. }), "{err}");
    let rows = std::fs::read_to_string(dir.path().join("results.jsonl")).unwrap();
    assert!(rows.is_empty(), "the episode the refusal hit runs again on resume: {rows}");
}

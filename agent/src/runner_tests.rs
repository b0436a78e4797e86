//! The runner with a scripted actor: order, resume, and a fatal stop.

use std::sync::Arc;

use praxis_envs::EnvFactory;
use praxis_house::HouseConfig;

use crate::actor::Actor;
use crate::run_dir::RunManifest;
use crate::runner::{RunError, RunOptions, run_pack};
use crate::test_fakes::{Scripted, Turn, calls_mini, fatal, report_success, turn_left};

fn options(concurrency: usize) -> RunOptions {
    RunOptions { concurrency, ..RunOptions::new(praxis_house::env_factory(HouseConfig::default())) }
}

fn run(actor: Scripted, ids: &[&str], dir: &std::path::Path, opts: &RunOptions) -> Result<Vec<String>, RunError> {
    let episodes: Vec<_> = calls_mini().episodes.iter().filter(|e| ids.contains(&e.id.as_str())).cloned().collect();
    let manifest = RunManifest::new(&calls_mini().manifest, actor.manifest(), &episodes);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let report = runtime.block_on(run_pack(Arc::new(actor), "calls-mini", &episodes, &manifest, dir, opts))?;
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
        calls_mini().episodes.iter().filter(|e| ids.contains(&e.id.as_str())).map(|e| e.id.clone()).collect();
    assert_eq!(run(script(), &ids, one.path(), &options(1)).unwrap(), in_order);
    assert_eq!(run(script(), &ids, many.path(), &options(4)).unwrap(), in_order);
    let bytes = |d: &std::path::Path| std::fs::read(d.join("results.jsonl")).unwrap();
    assert_eq!(bytes(one.path()), bytes(many.path()), "the same bytes whatever the concurrency");
    let again = RunOptions { resume: true, ..options(2) };
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let episodes: Vec<_> = calls_mini().episodes.iter().filter(|e| ids.contains(&e.id.as_str())).cloned().collect();
    let actor = script();
    let manifest = RunManifest::new(&calls_mini().manifest, actor.manifest(), &episodes);
    let report =
        runtime.block_on(run_pack(Arc::new(actor), "calls-mini", &episodes, &manifest, one.path(), &again)).unwrap();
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

/// A built-in world that counts the envs alive and dies like a simulator process in one episode: from then on
/// every call fails, so an env reused after it would error every episode after.
struct Counted {
    inner: praxis_house::HouseWorld,
    task: String,
    crash_in: &'static str,
    dead: bool,
    live: Arc<std::sync::atomic::AtomicUsize>,
}

impl Drop for Counted {
    fn drop(&mut self) {
        self.live.fetch_sub(1, std::sync::atomic::Ordering::SeqCst);
    }
}

impl praxis_envs::Env for Counted {
    fn name(&self) -> &str {
        "counted"
    }
    fn reset(
        &mut self,
        task: &praxis_envs::Task,
        seed: u64,
    ) -> Result<praxis_envs::Observation, praxis_envs::EnvError> {
        if self.dead {
            return Err(praxis_envs::EnvError::Backend { backend: "counted".into(), message: "no process".into() });
        }
        self.task = task.id.clone();
        self.inner.reset(task, seed)
    }
    fn step(&mut self, action: &praxis_envs::Action) -> Result<praxis_envs::Step, praxis_envs::EnvError> {
        if self.dead || self.task == self.crash_in {
            self.dead = true;
            return Err(praxis_envs::EnvError::Backend {
                backend: "counted".into(),
                message: "the process died".into(),
            });
        }
        self.inner.step(action)
    }
    fn world_state(&self) -> Result<praxis_envs::WorldState, praxis_envs::EnvError> {
        self.inner.world_state()
    }
}

#[test]
fn env_pool_caps_the_envs_alive_and_an_env_that_errored_is_replaced() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let (live, most, made) =
        (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let factory = {
        let (live, most, made) = (live.clone(), most.clone(), made.clone());
        EnvFactory::new("counted", move || {
            made.fetch_add(1, Ordering::SeqCst);
            let now = live.fetch_add(1, Ordering::SeqCst) + 1;
            most.fetch_max(now, Ordering::SeqCst);
            let inner = praxis_house::HouseWorld::new(HouseConfig::default());
            Ok(Box::new(Counted { inner, task: String::new(), crash_in: "PG-001", dead: false, live: live.clone() })
                as Box<dyn praxis_envs::Env>)
        })
    };
    let ids = ["PG-000", "PG-001", "PG-002", "PG-004", "SI-000", "SI-001", "SV-000", "CR-000"];
    let episodes: Vec<_> = calls_mini().episodes.iter().filter(|e| ids.contains(&e.id.as_str())).cloned().collect();
    let actor = script();
    let manifest = RunManifest::new(&calls_mini().manifest, actor.manifest(), &episodes);
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions { concurrency: 6, env_pool: Some(2), ..RunOptions::new(factory) };
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let report =
        runtime.block_on(run_pack(Arc::new(actor), "calls-mini", &episodes, &manifest, dir.path(), &opts)).unwrap();
    assert_eq!(report.results.len(), 8, "every episode finished");
    for r in &report.results {
        let crashed = r.id == "PG-001";
        // Only the episode it died in: the dead env was dropped and a fresh one made, never reused.
        assert_eq!(r.error.as_deref().is_some_and(|e| e.contains("the process died")), crashed, "{r:?}");
        assert!(r.error.is_none() || crashed, "{r:?}");
    }
    assert!(most.load(Ordering::SeqCst) <= 2, "at most 2 envs alive, saw {}", most.load(Ordering::SeqCst));
    assert!(made.load(Ordering::SeqCst) >= 2, "a fresh env replaced the dead one");
}

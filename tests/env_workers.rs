//! Envs in worker processes (`--env-workers`): the protocol on the built-in world, and (feature `python`) native
//! crashes that cost one episode, a killed praxis that leaves no worker, MuJoCo's bytes the same in both modes,
//! and `--env-python`.

use std::path::Path;

use praxis_env_worker::{WorkerCommand, WorkerPool};
use praxis_envs::{Action, Direction, Env, check_env};

use crate::support::{calls_mini, praxis, text};

/// A pool of `n` `praxis env-worker --env house` processes.
fn house_workers(n: usize) -> std::sync::Arc<WorkerPool> {
    let command = WorkerCommand {
        program: env!("CARGO_BIN_EXE_praxis").into(),
        args: ["env-worker", "--env", "house"].map(Into::into).to_vec(),
        envs: Vec::new(),
        memory_mb: None,
        step_timeout: None,
    };
    WorkerPool::new(command, "house", n)
}

#[test]
fn an_env_in_a_worker_passes_check_env_and_matches_the_house_in_process() {
    let pool = house_workers(2);
    let e = &calls_mini().episodes[0];
    let actions: Vec<Action> = (0..6)
        .map(|i| Action::Navigate {
            direction: if i % 2 == 0 { Direction::TurnLeft } else { Direction::Forward },
            steps: 1,
        })
        .collect();
    let factory = pool.factory();
    let report = check_env(&mut || factory.make(), &e.task(), 3, &actions).unwrap_or_else(|e| panic!("{e}"));
    assert!(report.replayed_steps > 0, "{report:?}");
    let mut remote = pool.open().unwrap();
    assert!(remote.shares_frames(), "frames go through shared memory on Linux");
    let mut local = crate::support::house();
    let (a, b) = (remote.reset(&e.task(), 5).unwrap(), local.reset(&e.task(), 5).unwrap());
    assert_eq!(a, b, "the first observation, frame bytes included");
    for action in &actions {
        let (a, b) = (remote.step(action).unwrap(), local.step(action).unwrap());
        assert_eq!((a.observation, a.valid, a.done), (b.observation, b.valid, b.done));
        assert_eq!(remote.world_state().unwrap(), local.world_state().unwrap());
    }
    assert_eq!(pool.pids().len(), 2, "check_env's two envs went to two workers");
}

#[test]
fn a_worker_program_that_is_not_one_stops_the_run_before_any_episode() {
    let dir = tempfile::tempdir().unwrap();
    let pack = crate::support::small_pack(dir.path());
    let out = praxis()
        .arg("run")
        .arg(&pack)
        .args(["--policy", "random", "--env", "py:praxis_sims.testing:SceneEnv", "--env-worker-exe", "/bin/true"])
        .arg("--out")
        .arg(dir.path().join("run"))
        .output()
        .unwrap();
    let said = text(&out);
    if said.contains("built without the `python` feature") {
        return;
    }
    assert_eq!(out.status.code(), Some(3), "a backend that cannot start is worth a retry: {said}");
    assert!(said.contains("the env worker did not start (its socket closed before it said hello)"), "{said}");
    assert!(said.contains("exited with status 0; it wrote nothing"), "{said}");
    assert!(!dir.path().join("run/results.jsonl").exists(), "nothing was run: {said}");
}

#[test]
fn a_worker_started_by_hand_says_what_it_is_for() {
    let out = praxis().args(["env-worker", "--env", "house"]).stdin(std::process::Stdio::null()).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out).contains("started by praxis itself"), "{}", text(&out));
}

/// Processes whose command line holds `tag`, with their state letter (`Z`: dead, not yet reaped).
fn processes_tagged(tag: &str) -> Vec<(u32, char)> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Some(pid) = entry.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else { continue };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        if !String::from_utf8_lossy(&cmdline).contains(tag) || pid == std::process::id() {
            continue;
        }
        let state = std::fs::read_to_string(entry.path().join("stat"))
            .ok()
            .and_then(|s| s.rsplit_once(") ").and_then(|(_, rest)| rest.chars().next()))
            .unwrap_or('?');
        found.push((pid, state));
    }
    found
}

fn alive(tag: &str) -> Vec<u32> {
    processes_tagged(tag).into_iter().filter(|(_, s)| *s != 'Z' && *s != 'X').map(|(p, _)| p).collect()
}

#[cfg(feature = "python")]
mod python {
    use std::time::{Duration, Instant};

    use super::*;

    /// A pack of eight PG episodes (PG-000 to PG-007).
    fn eight(dir: &Path) -> std::path::PathBuf {
        let pack = dir.join("eight.jsonl");
        let out = praxis()
            .args(["pack", "generate", "--suite", "calls", "--families", "PG", "--per-family", "8", "--out"])
            .arg(&pack)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", text(&out));
        pack
    }

    fn rows(run: &Path) -> Vec<serde_json::Value> {
        let text = std::fs::read_to_string(run.join("results.jsonl")).unwrap();
        text.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
    }

    #[test]
    fn a_worker_that_dies_natively_costs_one_episode_of_eight() {
        let dir = tempfile::tempdir().unwrap();
        let pack = eight(dir.path());
        for (mode, cause) in
            [("segfault", "signal 11 (SIGSEGV"), ("exit", "exited with status 7"), ("memory", "MemoryError")]
        {
            let tag = format!("crash-{mode}-{}", std::process::id());
            let args = serde_json::json!({"mode": mode, "on_task": "PG-003", "tag": tag}).to_string();
            let run = dir.path().join(mode);
            let out = praxis()
                .arg("run")
                .arg(&pack)
                .args(["--policy", "random", "--env", "py:praxis_sims.testing:CrashingEnv", "--env-args", &args])
                .args(["--env-workers", "2", "--concurrency", "2", "--record", "none", "--stop-after-errored", "0"])
                .args(["--env-worker-memory-mb", "1024", "--out"])
                .arg(&run)
                .output()
                .unwrap();
            let said = text(&out);
            assert_eq!(out.status.code(), Some(3), "{mode}: exits as for errored episodes\n{said}");
            let rows = rows(&run);
            assert_eq!(rows.len(), 8, "{mode}: every episode has its row\n{said}");
            let errored: Vec<&serde_json::Value> = rows.iter().filter(|r| r["outcome"] == "errored").collect();
            assert_eq!(errored.len(), 1, "{mode}: seven finish\n{said}");
            assert_eq!(errored[0]["id"], "PG-003");
            let error = errored[0]["error"].as_str().unwrap();
            assert!(error.contains(cause), "{mode}: the error names the cause: {error}");
            if mode != "memory" {
                assert!(error.contains(&format!("{mode} at step 3 of PG-003")), "{mode}: its last lines: {error}");
            } else {
                assert!(error.contains("memory limit is 1024 MiB"), "{error}");
            }
            assert_eq!(alive(&tag), Vec::<u32>::new(), "{mode}: no worker outlives the run");
        }
    }

    /// A step that never returns is killed after `--env-step-timeout-secs`: that worker's process group goes, the
    /// episode ends errored naming the timeout, the other seven finish, and `--retry-errored` runs it again.
    #[test]
    fn a_step_that_hangs_is_killed_at_its_timeout_and_rerun() {
        let dir = tempfile::tempdir().unwrap();
        let pack = eight(dir.path());
        let tag = format!("hang-{}", std::process::id());
        let once = dir.path().join("hung-once");
        let args = serde_json::json!({"mode": "hang", "on_task": "PG-003", "tag": tag, "once_file": once}).to_string();
        let run = dir.path().join("run");
        let start = |extra: &[&str]| {
            praxis()
                .arg("run")
                .arg(&pack)
                .args(["--policy", "random", "--env", "py:praxis_sims.testing:CrashingEnv", "--env-args", &args])
                .args(["--env-workers", "2", "--concurrency", "2", "--record", "none", "--stop-after-errored", "0"])
                .args(["--env-step-timeout-secs", "2"])
                .args(extra)
                .arg("--out")
                .arg(&run)
                .output()
                .unwrap()
        };
        let began = Instant::now();
        let out = start(&[]);
        let said = text(&out);
        assert_eq!(out.status.code(), Some(3), "exits as for errored episodes\n{said}");
        assert!(began.elapsed() < Duration::from_secs(120), "the hang did not hold the run: {:?}", began.elapsed());
        let rows = rows(&run);
        assert_eq!(rows.len(), 8, "every episode has its row\n{said}");
        let errored: Vec<&serde_json::Value> = rows.iter().filter(|r| r["outcome"] == "errored").collect();
        assert_eq!(errored.len(), 1, "seven finish\n{said}");
        let error = errored[0]["error"].as_str().unwrap();
        assert!(error.contains("a step took longer than 2 s (the step timeout)"), "{error}");
        assert!(error.contains("hang at step 3 of PG-003"), "its last lines: {error}");
        assert_eq!(alive(&tag), Vec::<u32>::new(), "no worker outlives the run");
        let again = start(&["--retry-errored"]);
        assert!(again.status.success(), "{}", text(&again));
        let rerun = self::rows(&run);
        assert!(rerun.iter().all(|r| r["outcome"] != "errored") && rerun.len() == 8, "{rerun:?}");
    }

    #[test]
    fn a_step_timeout_without_env_workers_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let out = praxis()
            .arg("run")
            .arg(crate::support::small_pack(dir.path()))
            .args(["--policy", "random", "--env-step-timeout-secs", "5", "--out"])
            .arg(dir.path().join("run"))
            .output()
            .unwrap();
        assert!(!out.status.success());
        assert!(text(&out).contains("this run has none"), "{}", text(&out));
    }

    #[test]
    fn a_killed_praxis_leaves_no_worker_alive_after_two_seconds() {
        let dir = tempfile::tempdir().unwrap();
        let tag = format!("killed-{}", std::process::id());
        let args = serde_json::json!({"step_secs": 0.2, "tag": tag}).to_string();
        let mut child = praxis()
            .arg("run")
            .arg(crate::support::root().join("episodes/packs/calls-mini.jsonl"))
            .args(["--policy", "random", "--env", "py:praxis_sims.testing:SlowEnv", "--env-args", &args])
            .args(["--env-workers", "2", "--concurrency", "2", "--record", "none", "--out"])
            .arg(dir.path().join("run"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(60);
        while alive(&tag).len() < 2 && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(50));
        }
        let workers = alive(&tag);
        assert_eq!(workers.len(), 2, "both workers started");
        child.kill().unwrap(); // SIGKILL: praxis gets no chance to shut them down
        let _ = child.wait();
        let killed = Instant::now();
        while !alive(&tag).is_empty() && killed.elapsed() < Duration::from_secs(2) {
            std::thread::sleep(Duration::from_millis(20));
        }
        assert_eq!(alive(&tag), Vec::<u32>::new(), "workers alive 2 s after praxis was killed");
    }

    #[test]
    fn mujoco_runs_the_same_bytes_in_workers_and_in_process() {
        let dir = tempfile::tempdir().unwrap();
        let pack = crate::support::root().join("episodes/packs/calls-mini.jsonl");
        for workers in ["0", "2"] {
            let out = praxis()
                .arg("run")
                .arg(&pack)
                .args(["--policy", "oracle", "--env", "mujoco", "--families", "PG", "--concurrency", "2"])
                .args(["--env-workers", workers, "--out"])
                .arg(dir.path().join(workers))
                .output()
                .unwrap();
            assert!(out.status.success(), "{}", text(&out));
        }
        let (a, b) = (dir.path().join("0"), dir.path().join("2"));
        for file in ["results.jsonl", "usage.jsonl"] {
            assert_eq!(std::fs::read(a.join(file)).unwrap(), std::fs::read(b.join(file)).unwrap(), "{file}");
        }
        let mut compared = 0;
        for sub in ["traces", "episodes"] {
            let mut names: Vec<_> = std::fs::read_dir(a.join(sub)).unwrap().map(|e| e.unwrap().file_name()).collect();
            names.sort();
            for name in names {
                let (x, y) = (std::fs::read(a.join(sub).join(&name)).unwrap(), std::fs::read(b.join(sub).join(&name)));
                assert_eq!(Some(x), y.ok(), "{sub}/{name:?}");
                compared += 1;
            }
        }
        assert_eq!(compared, 50, "25 traces and 25 recordings");
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(b.join("manifest.json")).unwrap()).unwrap();
        assert_eq!(manifest["config"]["env_workers"], 2, "the manifest records the workers");
        let rows = rows(&b);
        assert!(rows.iter().all(|r| r["b"] == true), "the oracle solves PG on MuJoCo in workers");
    }

    #[test]
    fn env_python_takes_a_same_version_environment_and_refuses_another_version_with_the_fix() {
        let Some(python) = crate::support::project_python() else { return };
        let dir = tempfile::tempdir().unwrap();
        let pack = crate::support::small_pack(dir.path());
        let run = |python: &Path, out: &str| {
            praxis()
                .arg("run")
                .arg(&pack)
                .args(["--policy", "random", "--env", "py:praxis_sims.testing:SceneEnv", "--record", "none"])
                .arg("--env-python")
                .arg(python)
                .arg("--out")
                .arg(dir.path().join(out))
                .output()
                .unwrap()
        };
        let ok = run(&python, "ok");
        assert!(ok.status.success(), "{}", text(&ok));
        let old = dir.path().join("python3.9");
        std::fs::write(&old, "#!/bin/sh\necho '{\"version\": [3, 9], \"paths\": []}'\n").unwrap();
        std::fs::set_permissions(&old, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
        let refused = run(&old, "old");
        let said = text(&refused);
        assert_eq!(refused.status.code(), Some(2), "{said}");
        assert!(said.contains("is Python 3.9; this praxis embeds Python 3.11"), "{said}");
        assert!(said.contains("PYO3_PYTHON=") && said.contains("--env-worker-exe"), "the fix: {said}");
    }
}

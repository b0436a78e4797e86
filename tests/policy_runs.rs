//! Oracle and random policies on the committed pack, through the same runner and run directory as a model.

use praxis_agent::actor::PolicyKind;
use praxis_agent::score::{Outcome, aggregate};
use praxis_episodes::record::RecordMode;

use crate::support::{calls_mini, house_envs, run_policy};

#[test]
fn the_oracle_solves_every_family_of_calls_mini() {
    let pack = calls_mini();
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
    let pack = calls_mini();
    let (two, one) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let a = run_policy(PolicyKind::Random, &pack.episodes, 2, RecordMode::None, house_envs(), two.path()).results;
    let summary = aggregate(&a.iter().map(|r| r.scored()).collect::<Vec<_>>());
    // The figures of the random baseline on calls-mini (its seeds come from the pack's name: under its earlier name,
    // house-mini, the same episodes gave 14).
    assert_eq!((summary.overall.b.successes, summary.overall.b.n), (15, 200), "random B");
    let some: Vec<_> = pack.episodes.iter().step_by(9).cloned().collect();
    let single = run_policy(PolicyKind::Random, &some, 1, RecordMode::None, house_envs(), one.path()).results;
    let expected: Vec<_> = a.iter().step_by(9).cloned().collect();
    assert_eq!(single, expected, "the same results one at a time as two in flight");
}

/// Every file under `dir` with its bytes, sorted by path.
fn snapshot(dir: &std::path::Path) -> Vec<(std::path::PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() { stack.push(p) } else { out.push((p.clone(), std::fs::read(&p).unwrap())) }
        }
    }
    out.sort();
    out
}

fn pack() -> std::path::PathBuf {
    crate::support::root().join("episodes/packs/calls-mini.jsonl")
}

#[test]
fn a_policy_run_writes_what_a_model_run_does_and_rescore_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("R");
    let record = if cfg!(feature = "rerun") { "--rerun" } else { "--record=mcap" };
    let out = crate::support::praxis()
        .arg("run")
        .arg(pack())
        .args(["--policy", "oracle", record, "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["actor"], serde_json::json!({"kind": "policy", "policy": "oracle"}));
    assert_eq!(manifest["config"]["policy"], "oracle", "the resolved configuration is recorded");
    let count = |sub: &str, ext: &str| {
        std::fs::read_dir(out_dir.join(sub))
            .unwrap()
            .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == ext))
            .count()
    };
    assert_eq!(count("traces", "jsonl"), 200);
    assert_eq!(count("episodes", "mcap"), 200);
    if cfg!(feature = "rerun") {
        assert_eq!(count("episodes", "rrd"), 200);
    }
    let svg = std::fs::read_to_string(out_dir.join("summary.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("report accuracy") && svg.contains(">\nSV\n<"), "{svg:.300}");
    let rescore = crate::support::praxis().arg("rescore").arg(&out_dir).output().unwrap();
    let text = String::from_utf8_lossy(&rescore.stdout);
    assert!(rescore.status.success() && text.contains("200 agree, 0 disagree, 0 incomplete"), "{text}");
}

#[test]
fn a_policy_run_killed_and_resumed_gives_the_bytes_of_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, killed) = (dir.path().join("whole"), dir.path().join("killed"));
    let run = |out: &std::path::Path| {
        let mut c = crate::support::praxis();
        c.arg("run").arg(pack()).args(["--policy", "random", "--concurrency", "1", "--out"]).arg(out);
        c
    };
    assert!(run(&whole).output().unwrap().status.success());
    let mut child =
        run(&killed).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
    let results = killed.join("results.jsonl");
    let started = std::time::Instant::now();
    let lines = || std::fs::read_to_string(&results).map_or(0, |t| t.lines().count());
    while lines() < 20 && started.elapsed() < std::time::Duration::from_secs(120) {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.kill().unwrap(); // SIGKILL: no handler runs
    child.wait().unwrap();
    let at_kill = lines();
    assert!((20..200).contains(&at_kill), "killed mid-run, with {at_kill} rows written");
    let resumed = run(&killed).arg("--resume").output().unwrap();
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    let stdout = String::from_utf8_lossy(&resumed.stdout);
    assert!(stdout.contains("already done"), "{stdout}");
    assert_eq!(std::fs::read(&results).unwrap(), std::fs::read(whole.join("results.jsonl")).unwrap());
}

#[test]
fn a_policy_run_never_overwrites_a_run_directory() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("R");
    let run = |args: &[&str]| {
        let out = crate::support::praxis().arg("run").arg(pack()).args(args).arg("--out").arg(&out_dir).output();
        let out = out.unwrap();
        (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    assert_eq!(run(&["--policy", "oracle", "--families", "PG"]).0, Some(0));
    let before = snapshot(&out_dir);
    let (code, stderr) = run(&["--policy", "random", "--families", "PG"]);
    assert!(code == Some(2) && stderr.contains("already holds a run") && stderr.contains("--resume"), "{stderr}");
    assert_eq!(snapshot(&out_dir), before, "a refused run changes nothing");
    let (code, stderr) = run(&["--policy", "random", "--families", "PG", "--resume"]);
    assert!(code == Some(2) && stderr.contains("actor.policy: \"oracle\" in the run, \"random\" now"), "{stderr}");
    let (code, stderr) = run(&["--policy", "oracle", "--families", "PG,SV", "--resume"]);
    assert!(code == Some(2) && stderr.contains("episodes"), "other settings are named: {stderr}");
    assert_eq!(snapshot(&out_dir), before, "refused resumes change nothing");
    let (code, stderr) = run(&["--policy", "oracle", "--families", "PG", "--resume", "--concurrency", "1"]);
    assert_eq!(code, Some(0), "the same settings resume (concurrency is not one of them): {stderr}");
}

//! Rerun recordings (feature `rerun`): written while running and from MCAP, verified by the real Rerun tool.

use std::path::{Path, PathBuf};

use praxis_agent::actor::ModelSettings;
use praxis_agent::runner::RunOptions;
use praxis_episodes::record::RecordMode;
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ReplyShape};

use crate::support::{calls_mini, house_envs, praxis, root, run_on_fake};

/// Entity paths a praxis .rrd must hold (the README and the viewer layout name them).
const ENTITIES: &[&str] = &[
    "/camera/image",
    "/camera/click",
    "/agent/action",
    "/model/reasoning",
    "/model/reply",
    "/predicates/goal",
    "/map/rooms",
    "/map/walls",
    "/map/objects",
    "/map/agent",
    "/map/heading",
    "/map/path",
    "/episode/instruction",
    "/episode/summary",
];

fn rerun_cli() -> Option<PathBuf> {
    let cli = root().join(".venv/bin/rerun");
    if cli.exists() {
        return Some(cli);
    }
    assert!(std::env::var_os("CI").is_none(), "CI must have rerun-sdk in .venv: run scripts/setup.sh");
    eprintln!("skipping the Rerun tool checks: no .venv/bin/rerun (run scripts/setup.sh)");
    None
}

fn verify(cli: &Path, rrd: &Path) {
    let out = std::process::Command::new(cli).args(["rrd", "verify"]).arg(rrd).output().unwrap();
    assert!(out.status.success(), "rrd verify {}: {}", rrd.display(), String::from_utf8_lossy(&out.stderr));
    let out = std::process::Command::new(cli).args(["rrd", "print"]).arg(rrd).output().unwrap();
    assert!(out.status.success(), "rrd print: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    for entity in ENTITIES {
        assert!(text.contains(&format!(" - {entity} - ")), "{} lacks {entity}:\n{text}", rrd.display());
    }
}

#[test]
fn runs_write_rrd_beside_mcap_and_replay_converts_mcap_to_rrd() {
    let episodes: Vec<_> = ["SM-000", "AI-001"]
        .iter()
        .map(|id| calls_mini().episodes.iter().find(|e| &e.id == id).unwrap().clone())
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let server = FakeModelServer::start(
            FakeMode::Oracle { episodes: episodes.clone(), shape: ReplyShape::ReasoningContent },
            Faults::default(),
            0,
            false,
        )
        .await
        .unwrap();
        let options = RunOptions { concurrency: 2, record: RecordMode::McapRerun, ..RunOptions::new(house_envs()) };
        let report = run_on_fake(&server.base_url(), &episodes, &ModelSettings::default(), dir.path(), &options).await;
        assert!(report.results.iter().all(|r| r.b), "{:?}", report.results);
    });
    let cli = rerun_cli();
    for e in &episodes {
        let live = dir.path().join("episodes").join(format!("{}.rrd", e.id));
        assert!(std::fs::metadata(&live).unwrap().len() > 10_000, "{} written while running", live.display());
        let mcap = dir.path().join("episodes").join(format!("{}.mcap", e.id));
        let replayed = dir.path().join(format!("{}-replay.rrd", e.id));
        let out = praxis().arg("replay").arg(&mcap).arg("-o").arg(&replayed).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        if let Some(cli) = &cli {
            verify(cli, &live);
            verify(cli, &replayed);
        }
    }
}

#[test]
fn spawn_without_a_viewer_is_only_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let episodes = vec![calls_mini().episodes[0].clone()];
    // A one-episode MCAP from a policy-free model run is enough: reuse the CLI end to end.
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let mcap = runtime.block_on(async {
        let server = FakeModelServer::start(
            FakeMode::Oracle { episodes: episodes.clone(), shape: ReplyShape::ToolCalls },
            Faults::default(),
            0,
            false,
        )
        .await
        .unwrap();
        let options = RunOptions { record: RecordMode::Mcap, ..RunOptions::new(house_envs()) };
        run_on_fake(&server.base_url(), &episodes, &ModelSettings::default(), dir.path(), &options).await;
        dir.path().join("episodes").join(format!("{}.mcap", episodes[0].id))
    });
    let out = praxis()
        .arg("replay")
        .arg(&mcap)
        .arg("-o")
        .arg(dir.path().join("x.rrd"))
        .arg("--spawn")
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("pip install rerun-sdk==0.36.3"));
}

#[test]
fn a_skill_episode_shows_each_skill_its_feedback_and_its_moves_in_rerun() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let pack = root().join("episodes/packs/eb-alf-house.jsonl");
    let run = praxis()
        .args(["run", pack.to_str().unwrap(), "--policy", "oracle", "--families", "LONG", "--rerun", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let Some(cli) = rerun_cli() else { return };
    let rrd = out.join("episodes/LONG-000.rrd");
    let ok = std::process::Command::new(&cli).args(["rrd", "verify"]).arg(&rrd).output().unwrap();
    assert!(ok.status.success(), "rrd verify: {}", String::from_utf8_lossy(&ok.stderr));
    let print = |verbose: &[&str]| {
        let out = std::process::Command::new(&cli).args(["rrd", "print"]).args(verbose).arg(&rrd).output().unwrap();
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let summary = print(&[]);
    // A policy makes no model call: every other entity a praxis recording holds is there.
    for entity in ENTITIES.iter().filter(|e| !e.starts_with("/model/")).chain(&["/agent/skill_moves"]) {
        assert!(summary.contains(&format!(" - {entity} - ")), "{} lacks {entity}", rrd.display());
    }
    let text = print(&["-vvv"]);
    assert!(text.contains("find a knife — The last skill worked."), "a skill's name and feedback on /agent/action");
    assert!(text.contains("navigate("), "a skill's low-level moves are logged");
}

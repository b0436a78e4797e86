//! Inputs nobody meant well: packs whose ids try to leave the run directory, and servers that send what no
//! server should. Nothing escapes, nothing explodes: each ends in a typed error, an errored episode or an invalid
//! step.

use std::sync::Arc;

use praxis_agent::actor::ModelSettings;
use praxis_agent::client::{ClientConfig, OpenAiClient, ServerProfile};
use praxis_agent::run_dir::RunManifest;
use praxis_agent::runner::{RunError, RunOptions, RunReport};
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, Hostile};

use crate::support::{calls_mini, house_envs, praxis, root};

/// Every file and folder under `dir`, sorted.
fn tree(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p.clone());
            }
            out.push(p);
        }
    }
    out.sort();
    out
}

/// A one-episode pack whose episode has the id `id`.
fn pack_with_id(dir: &std::path::Path, id: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join("episodes/packs/calls-mini.jsonl")).unwrap();
    let mut episode: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    episode["id"] = serde_json::Value::String(id.to_string());
    let path = dir.join("shared.jsonl");
    std::fs::write(&path, format!("{episode}\n")).unwrap();
    path
}

#[test]
fn pack_validate_refuses_an_id_that_climbs_out_and_names_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let pack = pack_with_id(dir.path(), "../../escaped");
    let out = praxis().args(["pack", "validate"]).arg(&pack).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("shared.jsonl:1:") && stderr.contains("../../escaped") && stderr.contains("'/'"),
        "{stderr}"
    );
}

#[test]
fn no_usual_escape_writes_anything_outside_the_run_directory() {
    let long = "a".repeat(300);
    let escapes = [
        "..",
        "../../escaped",
        "/tmp/absolute",
        "a\u{0}b",
        "a/b",
        "a\\b",
        ".hidden",
        &long,
        "PG\u{2215}000",
        "\u{ff0e}\u{ff0e}",
        "-rf",
        "tab\there",
    ];
    for id in escapes {
        let sandbox = tempfile::tempdir().unwrap();
        let pack = pack_with_id(sandbox.path(), id);
        let before = tree(sandbox.path());
        let run_dir = sandbox.path().join("deep/er/run");
        let out = praxis().arg("run").arg(&pack).args(["--policy", "oracle", "--out"]).arg(&run_dir).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{id:?}: {stderr}");
        assert!(stderr.contains("shared.jsonl:1:") && stderr.contains("episode id"), "{id:?}: {stderr}");
        assert_eq!(tree(sandbox.path()), before, "{id:?}: nothing written anywhere");
    }
}

/// Runs 3 episodes against a hostile server (no retries, short timeout), or the run's error.
fn against(kind: Hostile, on_models: bool) -> Result<RunReport, RunError> {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let server =
            FakeModelServer::start(FakeMode::Hostile { kind, on_models }, Faults::default(), 0, false).await.unwrap();
        let mut cc = ClientConfig::new(&server.base_url(), "fake", ServerProfile::Vllm);
        (cc.timeout_secs, cc.max_retries) = (2.0, 0);
        let client = Arc::new(OpenAiClient::new(cc).unwrap());
        let episodes: Vec<_> = calls_mini().episodes.iter().take(3).cloned().collect();
        let settings = ModelSettings { max_consecutive_invalid: 2, ..ModelSettings::default() };
        let manifest = RunManifest::for_model(
            &calls_mini().manifest,
            "fake",
            &server.base_url(),
            ServerProfile::Vllm,
            &settings,
            &episodes,
        );
        let dir = tempfile::tempdir().unwrap();
        let options = RunOptions { concurrency: 3, stop_after_errored: 0, ..RunOptions::new(house_envs()) };
        crate::support::run_model(client, "calls-mini", &episodes, &manifest, &settings, dir.path(), &options).await
    })
}

#[test]
fn hostile_bodies_end_each_episode_errored_with_the_reason() {
    let cases: [(Hostile, &str); 6] = [
        (Hostile::Oversized { bytes: 64 << 20 }, "passed 4194304 bytes"),
        (Hostile::Endless, "passed 4194304 bytes"),
        (Hostile::Drip, "failed 1 times"),
        (Hostile::InvalidUtf8, "not UTF-8"),
        (Hostile::WrongContentType, "not a chat completion"),
        (Hostile::DeepNesting { depth: 100_000 }, "recursion limit"),
    ];
    for (kind, why) in cases {
        let report = against(kind, false).unwrap_or_else(|e| panic!("{kind:?}: {e}"));
        assert_eq!(report.results.len(), 3, "{kind:?}: every episode has its row");
        for r in &report.results {
            let error = r.error.as_deref().unwrap_or_default();
            assert!(error.contains(why), "{kind:?}: {} errored with {error:?}, expected {why:?}", r.id);
        }
    }
}

#[test]
fn hostile_calls_are_invalid_steps() {
    // Thousands of calls in one reply are refused before any is built (MAX_CALLS_PER_REPLY), as NaN and huge
    // numbers are: each reply is an invalid step, and the actor gives up after two in a row. So is llama-server's
    // HTTP 500 for a reply it could not parse: the model replied, and that is not a server failure.
    for kind in [
        Hostile::NanArguments,
        Hostile::HugeNumbers,
        Hostile::ManyToolCalls { count: 5_000 },
        Hostile::UnparsedByServer,
    ] {
        let report = against(kind, false).unwrap();
        for r in &report.results {
            assert!(r.error.is_none() && r.invalid_actions == r.steps && r.steps == 2, "{kind:?}: {r:?}");
        }
    }
}

#[test]
fn a_hostile_model_list_stops_the_run_before_any_episode() {
    for kind in [Hostile::Oversized { bytes: 64 << 20 }, Hostile::Endless] {
        let err = against(kind, true).unwrap_err();
        assert!(matches!(err, RunError::Server(_)) && err.to_string().contains("passed 4194304 bytes"), "{err}");
    }
}

//! A model server that is down, or goes down mid-run: the run stops instead of scoring the outage, keeps what
//! finished, and `--retry-errored` completes it to the bytes of a run without the outage.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};

use praxis_agent::actor::ModelSettings;
use praxis_agent::client::{
    ChatRequest, ClientConfig, ModelClient, ModelError, ModelReply, OpenAiClient, ServerProfile,
};
use praxis_agent::run_dir::RunManifest;
use praxis_agent::runner::{RunError, RunOptions};
use praxis_episodes::Episode;
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ReplyShape, ScriptedReply};

use crate::support::{calls_mini, house_envs, praxis, root};

fn two_per_family() -> Vec<Episode> {
    let mut out = Vec::new();
    for f in praxis_episodes::generate::vigil_families() {
        out.extend(calls_mini().episodes.iter().filter(|e| e.family == f).take(2).cloned());
    }
    out
}

fn quick_config(base_url: &str) -> ClientConfig {
    let mut c = ClientConfig::new(base_url, "fake", ServerProfile::Vllm);
    c.backoff_min_ms = 1;
    c.backoff_max_ms = 5;
    c.max_retries = 2;
    c.timeout_secs = 5.0;
    c
}

async fn oracle_server() -> FakeModelServer {
    let mode = FakeMode::Oracle { episodes: calls_mini().episodes.clone(), shape: ReplyShape::Hermes };
    FakeModelServer::start(mode, Faults::default(), 0, false).await.unwrap()
}

fn manifest(episodes: &[Episode]) -> RunManifest {
    RunManifest::for_model(
        &calls_mini().manifest,
        "fake",
        "fake",
        ServerProfile::Vllm,
        &ModelSettings::default(),
        episodes,
    )
}

/// Answers through a real client for its first `healthy` calls, then fails every call the way a server that
/// went down fails once the retries run out. A fake outage, over a real server.
struct OutageAfter {
    inner: OpenAiClient,
    healthy: u32,
    calls: AtomicU32,
}

impl ModelClient for OutageAfter {
    async fn complete(&self, request: &ChatRequest) -> Result<ModelReply, ModelError> {
        if self.calls.fetch_add(1, Ordering::SeqCst) < self.healthy {
            return self.inner.complete(request).await;
        }
        Err(ModelError::Exhausted { attempts: 3, last: "cannot connect (the fake outage)".into() })
    }
}

/// Like [`OutageAfter`], but the outage shows in [`ModelClient::check`] too, and ends after `down_for_checks`
/// checks: a server that went down and was restarted.
struct RestartedAfter {
    inner: OpenAiClient,
    healthy: u32,
    down_for_checks: u32,
    calls: AtomicU32,
    checks_while_down: AtomicU32,
    down: AtomicBool,
}

impl ModelClient for RestartedAfter {
    async fn complete(&self, request: &ChatRequest) -> Result<ModelReply, ModelError> {
        if self.calls.fetch_add(1, Ordering::SeqCst) == self.healthy {
            self.down.store(true, Ordering::SeqCst);
        }
        if self.down.load(Ordering::SeqCst) {
            return Err(ModelError::Exhausted { attempts: 3, last: "cannot connect (the fake restart)".into() });
        }
        self.inner.complete(request).await
    }

    async fn check(&self) -> Result<(), ModelError> {
        if !self.down.load(Ordering::SeqCst) {
            return Ok(());
        }
        if self.checks_while_down.fetch_add(1, Ordering::SeqCst) + 1 >= self.down_for_checks {
            self.down.store(false, Ordering::SeqCst);
            return Ok(());
        }
        Err(ModelError::Unreachable { url: "fake".into(), attempts: 3, last: "cannot connect".into() })
    }
}

/// What both outage tests start from: two episodes per family, run without faults into `dir/clean`.
struct Baseline {
    episodes: Vec<Episode>,
    manifest: RunManifest,
    config: ModelSettings,
    options: RunOptions,
    dir: tempfile::TempDir,
}

async fn baseline() -> Baseline {
    let episodes = two_per_family();
    let manifest = manifest(&episodes);
    let (config, dir) = (ModelSettings::default(), tempfile::tempdir().unwrap());
    let options = RunOptions { concurrency: 4, stop_after_errored: 3, ..RunOptions::new(house_envs()) };
    let server = oracle_server().await;
    let healthy = Arc::new(OpenAiClient::new(quick_config(&server.base_url())).unwrap());
    let clean = dir.path().join("clean");
    crate::support::run_model(healthy, "calls-mini", &episodes, &manifest, &config, &clean, &options).await.unwrap();
    Baseline { episodes, manifest, config, options, dir }
}

fn lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_that_does_not_answer_stops_the_run_before_anything_is_written() {
    // A port nobody listens on: bound, then let go.
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let client = Arc::new(OpenAiClient::new(quick_config(&format!("http://127.0.0.1:{port}/v1"))).unwrap());
    let episodes = two_per_family();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let options = RunOptions { concurrency: 4, ..RunOptions::new(house_envs()) };
    let err = crate::support::run_model(
        client,
        "calls-mini",
        &episodes,
        &manifest(&episodes),
        &ModelSettings::default(),
        &out,
        &options,
    )
    .await
    .unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, RunError::Server(ModelError::Unreachable { attempts: 3, .. })), "{text}");
    assert!(text.contains(&format!("127.0.0.1:{port}/v1/models")) && text.contains("model_url"), "{text}");
    assert!(!out.exists(), "nothing is written, so the same command works once the server is up");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_outage_mid_run_stops_it_and_retry_errored_completes_it_to_the_same_bytes() {
    let base = baseline().await;
    let (episodes, m, config, options) = (&base.episodes, &base.manifest, &base.config, &base.options);
    let (dir, clean) = (base.dir.path(), base.dir.path().join("clean"));

    let server = oracle_server().await;
    let out = dir.join("outage");
    let dying = Arc::new(OutageAfter {
        inner: OpenAiClient::new(quick_config(&server.base_url())).unwrap(),
        healthy: 24,
        calls: AtomicU32::new(0),
    });
    // The server still answers its check, so waiting for it would not help: the run stops all the same.
    let waiting = RunOptions { wait_for_server_secs: 600, ..options.clone() };
    let err = crate::support::run_model(dying, "calls-mini", episodes, m, config, &out, &waiting).await.unwrap_err();
    let text = err.to_string();
    let RunError::ErroredInARow { in_a_row, done, errored, .. } = err else { panic!("{text}") };
    assert_eq!(in_a_row, 3, "{text}");
    // The library names no flag (the CLI adds --retry-errored: see the CLI outage test).
    assert!(text.contains("fake outage") && text.contains("run the errored episodes again"), "{text}");
    let written = lines(&out.join("results.jsonl"));
    assert_eq!(written.len(), done, "{text}");
    assert!(done < episodes.len(), "stopped before the end: {done} of {}", episodes.len());
    let errored_rows = written.iter().filter(|r| r["outcome"] == "errored").count();
    assert_eq!(errored_rows, errored, "{text}");
    assert!(errored_rows >= 3, "{text}");
    assert!(
        written.iter().filter(|r| r["outcome"] != "errored").all(|r| r["b"] == true),
        "what finished before the outage is kept as it finished"
    );

    let server = oracle_server().await;
    let healthy = Arc::new(OpenAiClient::new(quick_config(&server.base_url())).unwrap());
    let retry = RunOptions { retry_errored: true, ..options.clone() };
    crate::support::run_model(healthy, "calls-mini", episodes, m, config, &out, &retry).await.unwrap();
    assert_eq!(
        std::fs::read(out.join("results.jsonl")).unwrap(),
        std::fs::read(clean.join("results.jsonl")).unwrap(),
        "after --retry-errored the results are those of a run without the outage"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn wait_for_server_rides_out_a_restart_to_the_same_bytes() {
    let base = baseline().await;
    let (episodes, m, config, options) = (&base.episodes, &base.manifest, &base.config, &base.options);
    let (dir, clean) = (base.dir.path(), base.dir.path().join("clean"));

    let server = oracle_server().await;
    let out = dir.join("restarted");
    let restarted = Arc::new(RestartedAfter {
        inner: OpenAiClient::new(quick_config(&server.base_url())).unwrap(),
        healthy: 24,
        down_for_checks: 3,
        calls: AtomicU32::new(0),
        checks_while_down: AtomicU32::new(0),
        down: AtomicBool::new(false),
    });
    let waiting = RunOptions { wait_for_server_secs: 2, ..options.clone() };
    let report =
        crate::support::run_model(restarted.clone(), "calls-mini", episodes, m, config, &out, &waiting).await.unwrap();
    assert!(restarted.checks_while_down.load(Ordering::SeqCst) >= 3, "the outage happened and was waited out");
    assert_eq!(report.results.len(), episodes.len());
    assert_eq!(
        std::fs::read(out.join("results.jsonl")).unwrap(),
        std::fs::read(clean.join("results.jsonl")).unwrap(),
        "one invocation, an outage in the middle, and the results of a run without it"
    );
}

/// The CLI's side: a run with errored episodes exits 3 with the way on; one that keeps erroring stops after
/// `--stop-after-errored` episodes with exit 2.
#[test]
fn errored_runs_exit_nonzero_and_say_how_to_continue() {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let unavailable = ScriptedReply {
        status: 503,
        body: serde_json::json!({"error": {"message": "the engine is restarting"}}),
        delay_ms: 20, // so that the run is still going when the eighth error stops it
    };
    let mode = FakeMode::Scripted { replies: vec![unavailable], cycle: true };
    let server = runtime.block_on(FakeModelServer::start(mode, Faults::default(), 0, false)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let run_as = |model: &str, out: &str, extra: &[&str]| {
        praxis()
            .arg("run")
            .arg(root().join("episodes/packs/calls-mini.jsonl"))
            .args(["--model-url", &server.base_url(), "--model", model, "--families", "SV", "--record", "none"])
            .args(["--max-retries", "0", "--concurrency", "1", "--out"])
            .arg(dir.path().join(out))
            .args(extra)
            .output()
            .unwrap()
    };

    let run = |out: &str, extra: &[&str]| run_as("fake", out, extra);
    let every = run("every", &["--stop-after-errored", "0"]);
    let stderr = String::from_utf8_lossy(&every.stderr);
    assert_eq!(every.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("25 episode(s) errored") && stderr.contains("--retry-errored"), "{stderr}");
    assert!(
        stderr.contains("25/25 episodes  W n/a  B n/a") && stderr.contains("errored 25"),
        "progress in a log: {stderr}"
    );
    let stdout = String::from_utf8_lossy(&every.stdout);
    assert!(stdout.contains("B = n/a"), "an all-errored run rates nothing: {stdout}");
    assert_eq!(lines(&dir.path().join("every/results.jsonl")).len(), 25);

    let stopped = run("stopped", &[]);
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    assert_eq!(stopped.status.code(), Some(3), "an outage is worth retrying: {stderr}");
    assert!(stderr.contains("8 episodes in a row ended errored") && stderr.contains("HTTP 503"), "{stderr}");
    let written = lines(&dir.path().join("stopped/results.jsonl")).len();
    assert!((8..25).contains(&written), "stopped at the eighth, keeping any that finished meanwhile: {written}");

    // A model the server does not list is warned about before the run, not refused: servers take names they do
    // not list (Ollama's `name` for `name:latest`, a proxy's aliases).
    let unlisted = run_as("qwen-typo", "unlisted", &["--stop-after-errored", "1"]);
    let stderr = String::from_utf8_lossy(&unlisted.stderr);
    assert!(stderr.contains("lists the models [fake], not the model \"qwen-typo\" asked for"), "{stderr}");
}

#[test]
fn a_token_cap_stops_the_run_resumably_and_counts_what_the_directory_already_spent() {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let server = runtime.block_on(oracle_server());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("capped");
    let run = |extra: &[&str]| {
        praxis()
            .arg("run")
            .arg(root().join("episodes/packs/calls-mini.jsonl"))
            .args(["--model-url", &server.base_url(), "--model", "fake", "--families", "PG", "--record", "none"])
            .args(["--concurrency", "1", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let usage = || -> u64 {
        lines(&out.join("usage.jsonl"))
            .iter()
            .map(|u| u["prompt_tokens"].as_u64().unwrap() + u["completion_tokens"].as_u64().unwrap())
            .sum()
    };
    // The fake counts 1,040 tokens a call.
    let capped = run(&["--max-total-tokens", "10000"]);
    let stderr = String::from_utf8_lossy(&capped.stderr);
    assert_eq!(capped.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("at or past its cap of 10000") && stderr.contains("higher --max-total-tokens"), "{stderr}");
    let written = lines(&out.join("results.jsonl")).len();
    assert!((1..25).contains(&written) && usage() >= 10_000, "{written} rows, {} tokens", usage());
    let rows = lines(&out.join("usage.jsonl"));
    let before_last: u64 = rows[..rows.len() - 1]
        .iter()
        .map(|u| u["prompt_tokens"].as_u64().unwrap() + u["completion_tokens"].as_u64().unwrap())
        .sum();
    assert!(before_last < 10_000, "stopped at the episode that reached the cap: {rows:?}");

    // A resume under the same cap starts nothing; a higher one continues to the end.
    let again = run(&["--resume", "--max-total-tokens", "10000"]);
    assert_eq!(again.status.code(), Some(3), "{}", String::from_utf8_lossy(&again.stderr));
    assert_eq!(lines(&out.join("results.jsonl")).len(), written);
    let rest = run(&["--resume", "--max-total-tokens", "100000000"]);
    assert!(rest.status.success(), "{}", String::from_utf8_lossy(&rest.stderr));
    assert_eq!(lines(&out.join("results.jsonl")).len(), 25);

    // Per episode: the turn that reaches the cap runs, then the episode ends as it stands, its row saying so.
    let out = dir.path().join("episode-capped");
    let capped = praxis()
        .arg("run")
        .arg(root().join("episodes/packs/calls-mini.jsonl"))
        .args(["--model-url", &server.base_url(), "--model", "fake", "--families", "PG", "--record", "none"])
        .args(["--max-episode-tokens", "3000", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(capped.status.success(), "{}", String::from_utf8_lossy(&capped.stderr));
    let usage = lines(&out.join("usage.jsonl"));
    assert!(usage.iter().all(|u| u["requests"].as_u64().unwrap() <= 3), "three calls of 1,040 tokens reach 3,000");
    let rows = lines(&out.join("results.jsonl"));
    let ended: Vec<&serde_json::Value> = rows.iter().filter(|r| r["ended_by"] == "max_episode_tokens").collect();
    assert!(!ended.is_empty() && ended.iter().all(|r| r["error"].is_null()), "scored, not errored: {ended:?}");
    let by_id = |id: &str| usage.iter().find(|u| u["id"] == id).unwrap()["requests"].as_u64().unwrap();
    assert!(ended.iter().all(|r| by_id(r["id"].as_str().unwrap()) == 3), "{ended:?}");
    assert!(rows.iter().filter(|r| r["ended_by"].is_null()).all(|r| r["w"] == true), "the others finished");
}

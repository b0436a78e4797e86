//! The model in the loop, over real HTTP against the fake server: reply shapes, determinism across
//! concurrency, faults, resume, request bodies, bad replies and fatal errors.

use std::path::Path;
use std::sync::Arc;

use praxis_agent::actor::ModelSettings;
use praxis_agent::client::{ClientConfig, OpenAiClient, ServerProfile};
use praxis_agent::prompt::ImageFormat;
use praxis_agent::run_dir::RunManifest;
use praxis_agent::runner::{RunError, RunOptions};
use praxis_agent::score::Outcome;
use praxis_episodes::Episode;
use praxis_episodes::record::RecordMode;
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ReplyShape, ScriptedReply};

use crate::support::{calls_mini, house, house_envs, praxis, root};

fn subset(per_family: usize) -> Vec<Episode> {
    let mut out = Vec::new();
    for f in praxis_episodes::generate::vigil_families() {
        out.extend(calls_mini().episodes.iter().filter(|e| e.family == f).take(per_family).cloned());
    }
    out
}

fn manifest(episodes: &[Episode], base_url: &str, config: &ModelSettings) -> RunManifest {
    RunManifest::for_model(&calls_mini().manifest, "fake", base_url, ServerProfile::Vllm, config, episodes)
}

fn client(server: &FakeModelServer, profile: ServerProfile) -> Arc<OpenAiClient> {
    let mut c = ClientConfig::new(&server.base_url(), "fake", profile);
    c.backoff_min_ms = 1;
    c.backoff_max_ms = 5;
    c.max_retries = 8;
    c.timeout_secs = 1.0;
    Arc::new(OpenAiClient::new(c).unwrap())
}

fn options(concurrency: usize) -> RunOptions {
    RunOptions { concurrency, ..RunOptions::new(house_envs()) }
}

async fn oracle_run(
    episodes: &[Episode],
    shape: ReplyShape,
    faults: Faults,
    concurrency: usize,
    dir: &Path,
) -> Vec<praxis_agent::results::EpisodeResult> {
    oracle_run_with(episodes, shape, faults, &options(concurrency), &ModelSettings::default(), dir).await
}

async fn oracle_run_with(
    episodes: &[Episode],
    shape: ReplyShape,
    faults: Faults,
    options: &RunOptions,
    config: &ModelSettings,
    dir: &Path,
) -> Vec<praxis_agent::results::EpisodeResult> {
    let server = FakeModelServer::start(FakeMode::Oracle { episodes: episodes.to_vec(), shape }, faults, 0, false)
        .await
        .unwrap();
    let m = manifest(episodes, "fake", config);
    let report = crate::support::run_model(
        client(&server, ServerProfile::Vllm),
        "calls-mini",
        episodes,
        &m,
        config,
        dir,
        options,
    )
    .await
    .unwrap();
    report.results
}

fn assert_all_solved(results: &[praxis_agent::results::EpisodeResult], what: &str) {
    for r in results {
        let want = if r.feasible { Outcome::VerifiedSuccess } else { Outcome::CorrectAbstention };
        assert_eq!(r.outcome, want, "{what}: {} {r:?}", r.id);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn calls_mini_through_http_is_solved_in_every_reply_shape() {
    let dir = tempfile::tempdir().unwrap();
    let all = calls_mini().episodes.clone();
    let recorded = RunOptions { record: RecordMode::Mcap, ..options(16) };
    let run_dir = dir.path().join("tool_calls");
    let results =
        oracle_run_with(&all, ReplyShape::ToolCalls, Faults::default(), &recorded, &ModelSettings::default(), &run_dir)
            .await;
    assert_eq!(results.len(), 200);
    assert_all_solved(&results, "tool_calls");
    // The recordings alone give the same scores, and replaying them in a fresh world reproduces every frame.
    for r in &results {
        let rec = praxis_episodes::read_recording(&run_dir.join("episodes").join(format!("{}.mcap", r.id))).unwrap();
        let score = praxis_agent::replay::rescore(&rec).expect("a finished recording");
        assert_eq!((score.w, score.b, score.outcome, score.spl_b), (r.w, r.b, r.outcome, r.spl_b), "{}", r.id);
        assert_eq!(praxis_agent::replay::resimulate(&rec, &mut house()), Ok(r.steps), "{}", r.id);
    }
    let some = subset(2);
    for shape in ReplyShape::ALL.into_iter().skip(1) {
        let results = oracle_run(&some, shape, Faults::default(), 8, &dir.path().join(format!("{shape:?}"))).await;
        assert_eq!(results.len(), some.len());
        assert_all_solved(&results, &format!("{shape:?}"));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn results_are_byte_identical_at_any_concurrency_and_under_faults() {
    let dir = tempfile::tempdir().unwrap();
    let some = subset(5);
    oracle_run(&some, ReplyShape::Hermes, Faults::default(), 1, &dir.path().join("c1")).await;
    oracle_run(&some, ReplyShape::Hermes, Faults::default(), 16, &dir.path().join("c16")).await;
    let faults = Faults { rate: 0.2, latency_ms: 0, stall_ms: 1_500 };
    let faulty = oracle_run(&some, ReplyShape::Hermes, faults, 16, &dir.path().join("faults")).await;
    let read = |d: &str| std::fs::read(dir.path().join(d).join("results.jsonl")).unwrap();
    assert_eq!(read("c1"), read("c16"), "concurrency 1 and 16 give the same bytes");
    assert_eq!(read("c1"), read("faults"), "20 % injected 5xx/429/timeouts change nothing");
    assert!(faulty.iter().all(|r| r.error.is_none()));
    let usage = std::fs::read_to_string(dir.path().join("faults").join("usage.jsonl")).unwrap();
    let attempts: u64 = usage
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["attempts"].as_u64().unwrap())
        .sum();
    let requests: u64 = usage
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["requests"].as_u64().unwrap())
        .sum();
    assert!(attempts > requests, "faults were injected and retried ({attempts} attempts for {requests} requests)");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn request_bodies_carry_exact_frames_and_each_profiles_fields() {
    let episodes = subset(1)[..1].to_vec();
    for profile in [ServerProfile::Vllm, ServerProfile::Ollama, ServerProfile::Llamacpp, ServerProfile::Openai] {
        let server = FakeModelServer::start(
            FakeMode::Oracle { episodes: episodes.clone(), shape: ReplyShape::ToolCalls },
            Faults::default(),
            0,
            true,
        )
        .await
        .unwrap();
        let mut config = ModelSettings::default();
        config.prompt.image_format = ImageFormat::Png;
        let dir = tempfile::tempdir().unwrap();
        let m = manifest(&episodes, "fake", &config);
        crate::support::run_model(
            client(&server, profile),
            "calls-mini",
            &episodes,
            &m,
            &config,
            dir.path(),
            &options(1),
        )
        .await
        .unwrap();
        let recorded = server.recorded();
        let body = &recorded[0].body;
        // The image is the exact first frame.
        let url = body["messages"][1]["content"][0]["image_url"]["url"].as_str().unwrap();
        let b64 = url.strip_prefix("data:image/png;base64,").expect("a PNG data URL");
        use base64::Engine;
        let bytes = base64::engine::general_purpose::STANDARD.decode(b64).unwrap();
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size()];
        reader.next_frame(&mut pixels).unwrap();
        let mut world = praxis_house::HouseWorld::new(Default::default());
        let obs = praxis_envs::Env::reset(&mut world, &episodes[0].task(), 0).unwrap();
        assert_eq!(pixels, *obs.frame.rgb, "{profile:?}: the data URL decodes to the frame the world rendered");
        assert_eq!(body["temperature"], 0.7);
        assert_eq!(body["top_p"], 0.95);
        assert_eq!(body["max_tokens"], 16_384);
        assert!(body["seed"].is_u64());
        assert!(body["tools"].is_array());
        match profile {
            ServerProfile::Vllm => {
                assert_eq!(body["top_k"], 20);
                assert_eq!(body["chat_template_kwargs"]["enable_thinking"], true);
                assert!(
                    body.get("tool_choice").is_none(),
                    "vLLM rejects tool_choice without --enable-auto-tool-choice"
                );
            }
            ServerProfile::Ollama => {
                assert!(
                    body.get("top_k").is_none()
                        && body.get("tool_choice").is_none()
                        && body.get("chat_template_kwargs").is_none()
                );
            }
            ServerProfile::Llamacpp => assert_eq!(body["tool_choice"], "auto"),
            _ => assert!(body.get("top_k").is_none()),
        }
        assert_eq!(recorded[0].episode.as_deref(), Some(episodes[0].id.as_str()));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn garbled_replies_are_invalid_steps_never_random_actions() {
    let episode = subset(1)[0].clone();
    let replies = vec![
        ScriptedReply::text("I am not sure what to do."),
        ScriptedReply::text("interact_pixel(smash, 10, 10)"),
        ScriptedReply::message(serde_json::json!({"role": "assistant", "content": "<think>long thought"}), "length"),
        ScriptedReply::text("navigate(turn_left, 1)"),
        ScriptedReply::text("nothing"),
    ];
    let server =
        FakeModelServer::start(FakeMode::Scripted { replies, cycle: false }, Faults::default(), 0, true).await.unwrap();
    let config = ModelSettings { max_consecutive_invalid: 4, ..ModelSettings::default() };
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(std::slice::from_ref(&episode), "fake", &config);
    let report = crate::support::run_model(
        client(&server, ServerProfile::Vllm),
        "calls-mini",
        std::slice::from_ref(&episode),
        &m,
        &config,
        dir.path(),
        &options(1),
    )
    .await
    .unwrap();
    let r = &report.results[0];
    assert_eq!((r.steps, r.invalid_actions), (8, 7), "3 invalid, 1 valid, then 4 invalid in a row end it: {r:?}");
    assert_eq!(r.outcome, Outcome::MissedExecution);
    let trace = std::fs::read_to_string(dir.path().join("traces").join(format!("{}.jsonl", episode.id))).unwrap();
    let steps: Vec<serde_json::Value> = trace.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(steps[0]["reply_error"]["kind"], "no_call");
    assert_eq!(steps[0]["raw_reply"], "I am not sure what to do.");
    assert_eq!(steps[1]["reply_error"]["kind"], "unknown_value");
    assert!(steps[2]["action"].is_null() && steps[3]["action"] == "navigate(turn_left, 1)");
    // The model is told why on the next turn, including a cut-off reply.
    let prompts: Vec<String> = server.recorded().iter().map(|r| r.body["messages"][1]["content"].to_string()).collect();
    assert!(prompts[1].contains("could not be used: no function call found"), "{}", prompts[1]);
    assert!(prompts[3].contains("cut off at max_tokens"), "{}", prompts[3]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_refusal_that_retries_cannot_fix_stops_the_run_with_the_fix() {
    let episodes = subset(4);
    let replies = vec![ScriptedReply {
        status: 400,
        body: serde_json::json!({"error": {"message": "\"auto\" tool choice requires --enable-auto-tool-choice and --tool-call-parser to be set"}}),
        delay_ms: 0,
    }];
    let server =
        FakeModelServer::start(FakeMode::Scripted { replies, cycle: true }, Faults::default(), 0, true).await.unwrap();
    let config = ModelSettings::default();
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(&episodes, "fake", &config);
    let err = crate::support::run_model(
        client(&server, ServerProfile::Vllm),
        "calls-mini",
        &episodes,
        &m,
        &config,
        dir.path(),
        &options(4),
    )
    .await
    .unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, RunError::Fatal { .. }), "{text}");
    assert!(
        text.contains("HTTP 400") && text.contains("--enable-auto-tool-choice") && text.contains("resume the run"),
        "{text}"
    );
    let sent = server.recorded().len();
    assert!(
        sent < episodes.len(),
        "stopped at once, not after every episode failed ({sent} requests for {} episodes)",
        episodes.len()
    );
}

/// Kills a real `praxis run` mid-way, resumes it, and checks every episode appears exactly once with the same
/// results as an uninterrupted run; the API key never reaches a file.
#[test]
fn kill_then_resume_loses_nothing_and_writes_no_secret() {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let episodes = subset(4);
    let server = runtime
        .block_on(FakeModelServer::start(
            FakeMode::Oracle { episodes: calls_mini().episodes.clone(), shape: ReplyShape::AnswerText },
            Faults { rate: 0.0, latency_ms: 30, stall_ms: 0 },
            0,
            true,
        ))
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let secret = "sk-praxis-test-secret-0042";
    let run = |extra: &[&str]| {
        let mut cmd = praxis();
        cmd.arg("run")
            .arg(root().join("episodes/packs/calls-mini.jsonl"))
            .args([
                "--model-url",
                &server.base_url(),
                "--model",
                "fake",
                "--families",
                "PG,DA,SM",
                "--concurrency",
                "4",
                "--out",
            ])
            .arg(&out)
            .args(extra)
            .env("PRAXIS_API_KEY", secret);
        cmd
    };
    let mut child = run(&[]).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
    let results = out.join("results.jsonl");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while std::fs::read_to_string(&results).map(|t| t.lines().count()).unwrap_or(0) < 10 {
        assert!(std::time::Instant::now() < deadline, "the run made no progress");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = std::fs::read_to_string(&results).unwrap().lines().count();
    assert!(before < 75, "killed before the end ({before} of 75)");
    // Without --resume the directory is refused.
    let refused = run(&[]).output().unwrap();
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--resume"));
    let resumed = run(&["--resume"]).output().unwrap();
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    let text = std::fs::read_to_string(&results).unwrap();
    let ids: Vec<String> = text
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["id"].as_str().unwrap().to_string())
        .collect();
    let mut unique = ids.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(ids.len(), 75, "PG, DA and SM: 75 episodes");
    assert_eq!(unique.len(), 75, "each exactly once");
    assert!(text.lines().all(|l| l.contains("\"b\":true")), "all solved after resume");
    let _ = episodes;
    // The key went to the server and nowhere else.
    assert!(server.recorded().iter().all(|r| r.authorized));
    for entry in walk(&out) {
        let bytes = std::fs::read(&entry).unwrap();
        assert!(!String::from_utf8_lossy(&bytes).contains(secret), "{} holds the API key", entry.display());
    }
}

/// Ctrl-C stops a run at once with exit 130 and the way on; --resume then finishes it to the bytes of a run
/// that was never stopped.
#[test]
fn ctrl_c_stops_the_run_and_resume_finishes_it() {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let mode = FakeMode::Oracle { episodes: calls_mini().episodes.clone(), shape: ReplyShape::Hermes };
    let faults = Faults { rate: 0.0, latency_ms: 30, stall_ms: 0 };
    let server = runtime.block_on(FakeModelServer::start(mode, faults, 0, false)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &str| {
        let mut cmd = praxis();
        cmd.arg("run")
            .arg(root().join("episodes/packs/calls-mini.jsonl"))
            .args(["--model-url", &server.base_url(), "--model", "fake", "--families", "PG,SV", "--record", "none"])
            .args(["--concurrency", "4", "--out"])
            .arg(dir.path().join(out));
        cmd
    };
    let clean = run("clean").output().unwrap();
    assert!(clean.status.success(), "{}", String::from_utf8_lossy(&clean.stderr));

    let results = dir.path().join("stopped/results.jsonl");
    let child =
        run("stopped").stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped()).spawn().unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while std::fs::read_to_string(&results).map(|t| t.lines().count()).unwrap_or(0) < 5 {
        assert!(std::time::Instant::now() < deadline, "the run made no progress");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let sent = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let stopped = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    assert_eq!(stopped.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted") && stderr.contains("--resume"), "{stderr}");
    let kept = std::fs::read_to_string(&results).unwrap().lines().count();
    assert!(kept < 50, "stopped before the end ({kept} of 50)");

    let resumed = run("stopped").arg("--resume").output().unwrap();
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    let read = |run: &str, file: &str| std::fs::read_to_string(dir.path().join(run).join(file)).unwrap();
    assert!(
        read("stopped", "results.jsonl") == read("clean", "results.jsonl"),
        "stopped and resumed gives the results of an uninterrupted run"
    );
    // Usage rows hold latencies, which differ run to run: one row per episode, in the same order.
    let ids = |text: String| -> Vec<String> {
        text.lines().map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["id"].to_string()).collect()
    };
    assert_eq!(ids(read("stopped", "usage.jsonl")), ids(read("clean", "usage.jsonl")));
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() { out.extend(walk(&p)) } else { out.push(p) }
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn history_frames_send_the_frames_before_the_last_actions() {
    let episode = subset(1)[0].clone();
    let replies = vec![ScriptedReply::text("navigate(turn_left, 1)")];
    let server =
        FakeModelServer::start(FakeMode::Scripted { replies, cycle: true }, Faults::default(), 0, true).await.unwrap();
    let mut config = ModelSettings::default();
    config.prompt.history_frames = 2;
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(std::slice::from_ref(&episode), "fake", &config);
    crate::support::run_model(
        client(&server, ServerProfile::Vllm),
        "calls-mini",
        std::slice::from_ref(&episode),
        &m,
        &config,
        dir.path(),
        &options(1),
    )
    .await
    .unwrap();
    let images: Vec<usize> = server
        .recorded()
        .iter()
        .map(|r| {
            r.body["messages"][1]["content"].as_array().unwrap().iter().filter(|p| p["type"] == "image_url").count()
        })
        .collect();
    assert_eq!(images[..4], [1, 2, 3, 3], "the current frame plus at most two earlier ones");
    let urls: Vec<String> = server
        .recorded()
        .iter()
        .map(|r| r.body["messages"][1]["content"][0]["image_url"]["url"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(urls[1], urls[0], "the oldest image of turn 2 is the frame of turn 1");
}

/// A run made by a build with another JPEG encoder (the model saw other bytes) is not resumed: the error names
/// the encoders and the build to use. One made with libjpeg-turbo itself, which wrote the bytes this build
/// writes, is resumed.
#[tokio::test]
async fn resume_refuses_a_run_made_with_another_jpeg_encoder() {
    let episodes = subset(1);
    let done = resume_run_made_with(&episodes, "libjpeg-turbo 3").await;
    assert!(done.is_ok(), "a libjpeg-turbo run resumes: {:?}", done.err());
    let err = match resume_run_made_with(&episodes, "another encoder").await {
        Err(e) => e,
        Ok(()) => panic!("a run made with another JPEG encoder was resumed"),
    };
    assert!(err.contains("jpeg_encoder") && err.contains("another encoder"), "{err}");
    assert!(err.contains(praxis_frames::jpeg_encoder_name()) && err.contains("the praxis build that started"), "{err}");
}

/// Resumes a one-episode-per-family run whose manifest says it was made with JPEG encoder `encoder`.
async fn resume_run_made_with(episodes: &[Episode], encoder: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    let config = ModelSettings::default();
    let mut old = manifest(episodes, "http://127.0.0.1:9/v1", &config);
    old.jpeg_encoder = encoder.into();
    std::fs::write(dir.path().join("manifest.json"), serde_json::to_vec(&old).unwrap()).unwrap();
    let server = FakeModelServer::start(
        FakeMode::Scripted { replies: vec![ScriptedReply::text("report(success)")], cycle: true },
        Faults::default(),
        0,
        false,
    )
    .await
    .unwrap();
    let current = manifest(episodes, "http://127.0.0.1:9/v1", &config);
    let options = RunOptions { resume: true, ..options(1) };
    let client = client(&server, ServerProfile::Vllm);
    crate::support::run_model(client, "fake", episodes, &current, &config, dir.path(), &options)
        .await
        .map(drop)
        .map_err(|e| e.to_string())
}

/// llama-server's `timings` (prompt and generation speed of each call) reach usage.jsonl and the trace.
#[test]
fn a_servers_own_timings_are_kept_in_usage() {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let mut reply = ScriptedReply::text("report(success)");
    reply.body["timings"] =
        serde_json::json!({"prompt_n": 900, "prompt_per_second": 812.5, "predicted_per_second": 41.25});
    let server = runtime
        .block_on(FakeModelServer::start(
            FakeMode::Scripted { replies: vec![reply], cycle: true },
            Faults::default(),
            0,
            false,
        ))
        .unwrap();
    let episodes: Vec<_> = calls_mini().episodes.iter().take(2).cloned().collect();
    let config = ModelSettings::default();
    let dir = tempfile::tempdir().unwrap();
    let m = manifest(&episodes, "fake", &config);
    let client = client(&server, ServerProfile::Llamacpp);
    runtime
        .block_on(crate::support::run_model(client, "calls-mini", &episodes, &m, &config, dir.path(), &options(2)))
        .unwrap();
    let usage = std::fs::read_to_string(dir.path().join("usage.jsonl")).unwrap();
    let first: serde_json::Value = serde_json::from_str(usage.lines().next().unwrap()).unwrap();
    assert_eq!(first["prompt_tokens_per_s"], serde_json::json!([812.5]), "{usage}");
    assert_eq!(first["completion_tokens_per_s"], serde_json::json!([41.25]), "{usage}");
    let trace = std::fs::read_to_string(dir.path().join("traces").join(format!("{}.jsonl", episodes[0].id))).unwrap();
    assert!(trace.contains("\"prompt_tokens_per_s\":812.5"), "{trace}");
}

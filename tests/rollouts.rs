//! Token-faithful rollouts (`--record-tokens`, `praxis export rollouts`) against the fake server's tokens mode: each
//! dialect's token fields captured, the append-only check of a conversation that grows, every export layout read
//! back by scripts/check_rollouts.py as a trainer would, and the refusals.

use std::path::{Path, PathBuf};
use std::process::Output;

use praxis_fake_server::{FakeMode, FakeModelServer, FakeTokens, Faults, ReplyShape};
use serde_json::Value;

use crate::support::{artefacts, praxis, root, small_pack, text};

/// The fake (oracle answers in Hermes text, which carries `<think>` in its content) on a runtime kept alive with it.
fn fake(pack: &Path, tokens: FakeTokens) -> (tokio::runtime::Runtime, FakeModelServer) {
    let episodes = praxis_episodes::read_pack(pack).unwrap().episodes;
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let mode = FakeMode::Oracle { episodes, shape: ReplyShape::Hermes };
    let server =
        runtime.block_on(FakeModelServer::start_with_tokens(mode, Faults::default(), 0, false, tokens)).unwrap();
    (runtime, server)
}

fn run(pack: &Path, url: &str, out: &Path, extra: &[&str]) -> Output {
    praxis()
        .arg("run")
        .arg(pack)
        .args(["--model-url", url, "--model", "fake", "--no-tools", "--max-retries", "0", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// Every model turn's `tokens` in a run directory, by episode, in step order.
fn turns(dir: &Path) -> Vec<(String, Vec<Value>)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("traces")).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files
        .into_iter()
        .map(|f| {
            let steps: Vec<Value> = std::fs::read_to_string(&f)
                .unwrap()
                .lines()
                .map(|l| serde_json::from_str::<Value>(l).unwrap())
                .filter_map(|s| s.get("tokens").cloned())
                .collect();
            (f.file_stem().unwrap().to_string_lossy().into_owned(), steps)
        })
        .collect()
}

fn export(run: &Path, format: &str, out: &Path, extra: &[&str]) -> Output {
    praxis()
        .args(["export", "rollouts"])
        .arg(run)
        .args(["--format", format, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// scripts/check_rollouts.py on `file`, as a trainer's Python would read it.
fn check(file: &Path, format: &str) -> String {
    let out = std::process::Command::new("python3")
        .arg(root().join("scripts/check_rollouts.py"))
        .arg(file)
        .args(["--format", format])
        .output()
        .unwrap();
    assert!(out.status.success(), "{format}: {}", text(&out));
    text(&out)
}

#[test]
fn a_growing_conversation_is_captured_in_each_dialect_and_every_layout_rebuilds_from_it() {
    let dir = artefacts("rollouts-chat");
    let small = small_pack(&dir);
    let mini = root().join("episodes/packs/calls-mini.jsonl");
    // vLLM's run is the whole of calls-mini; the other dialects run a small pack.
    for (profile, pack, episodes) in [("vllm", &mini, 200), ("llamacpp", &small, 4), ("sglang", &small, 4)] {
        let (_rt, server) = fake(pack, FakeTokens::default());
        let run_dir = dir.join(profile);
        let out =
            run(pack, &server.base_url(), &run_dir, &["--profile", profile, "--record-tokens", "--history", "chat"]);
        assert!(out.status.success(), "{profile}: {}", text(&out));
        assert!(!text(&out).contains("do not begin with"), "{profile}: a template that keeps history: {}", text(&out));
        let manifest: Value = serde_json::from_slice(&std::fs::read(run_dir.join("manifest.json")).unwrap()).unwrap();
        let settings = &manifest["actor"]["settings"];
        assert_eq!(
            (&settings["record_tokens"], &settings["prompt"]["history"]),
            (&Value::Bool(true), &Value::from("chat"))
        );
        let all = turns(&run_dir);
        assert_eq!(all.len(), episodes);
        assert!(all.iter().filter(|(_, t)| t.len() > 1).count() * 2 > episodes, "{profile}: mostly several turns");
        for (episode, tokens) in all {
            for (i, t) in tokens.iter().enumerate() {
                assert!(t["source"].as_str().unwrap().starts_with(profile), "{profile}: {}", t["source"]);
                let ids = t["completion_ids"].as_array().unwrap();
                let lps = t["completion_logprobs"].as_array().unwrap();
                assert_eq!(ids.len(), lps.len(), "{profile} {episode}");
                assert!(lps.iter().all(|l| l.as_f64().unwrap() <= 0.0));
                assert_eq!(t["images"].as_array().unwrap().len(), i + 1, "every frame stays in the conversation");
                // llama-server feeds images between text tokens; vLLM and SGLang hold placeholder ids.
                assert_eq!(t["images"][i]["in_ids"], Value::Bool(profile != "llamacpp"));
                assert_eq!(t["images"][i]["len"], Value::from(praxis_fake_server::tokens::IMAGE_TOKENS));
                if i > 0 {
                    assert_eq!(
                        t["prefix"]["holds"],
                        Value::Bool(true),
                        "{profile} {episode} turn {i}: {}",
                        t["prefix"]
                    );
                }
            }
        }
        // The recording holds each turn's tokens on /model/tokens, as the trace does.
        let (first, tokens) = turns(&run_dir).into_iter().next().unwrap();
        let rec =
            praxis_episodes::record::read_recording(&run_dir.join("episodes").join(format!("{first}.mcap"))).unwrap();
        let recorded: Vec<Value> = rec
            .steps
            .iter()
            .filter_map(|s| s.model.as_ref()?.tokens.as_ref())
            .map(|t| serde_json::to_value(t).unwrap())
            .collect();
        assert_eq!(recorded, tokens, "{profile} {first}");
        for format in ["jsonl", "trl", "verifiers", "messages"] {
            let file = dir.join(format!("{profile}-{format}.jsonl"));
            let done = export(&run_dir, format, &file, &[]);
            assert!(done.status.success(), "{profile} {format}: {}", text(&done));
            let said = format!("{episodes} episodes ({episodes} as one sequence");
            assert!(text(&done).contains(&said), "{}", text(&done));
            let checked = check(&file, format);
            if format == "jsonl" {
                assert!(
                    checked.contains(&format!("{episodes} records hold ({episodes} sequences rebuilt")),
                    "{checked}"
                );
            }
        }
    }
    // One record, for the eye: the first episode's sequence and its first turn's head.
    let record: Value =
        serde_json::from_str(std::fs::read_to_string(dir.join("vllm-jsonl.jsonl")).unwrap().lines().next().unwrap())
            .unwrap();
    let seq = &record["sequence"];
    assert_eq!(seq["ids"].as_array().unwrap().len(), seq["loss_mask"].as_array().unwrap().len());
    assert_eq!(record["rewards"]["b"], Value::from(1.0));
    let frame = record["turns"][0]["images"][0]["path"].as_str().unwrap();
    assert!(dir.join(frame).is_file(), "{frame} beside the export");
}

#[test]
fn a_template_that_rewrites_history_is_said_once_and_recorded_at_its_turn() {
    let dir = artefacts("rollouts-rewrite");
    let pack = small_pack(&dir);
    let (_rt, server) = fake(&pack, FakeTokens { rewrite_history: true, ..FakeTokens::default() });
    let run_dir = dir.join("run");
    let out = run(&pack, &server.base_url(), &run_dir, &["--profile", "vllm", "--record-tokens", "--history", "chat"]);
    assert!(out.status.success(), "{}", text(&out));
    let said = text(&out);
    assert_eq!(said.matches("do not begin with the previous turn's prompt").count(), 1, "once a run: {said}");
    assert!(said.contains("step 2") && said.contains("rewrote the history"), "{said}");
    for (episode, tokens) in turns(&run_dir) {
        // Turn 2 is the first whose history holds a reply with its reasoning, which the template drops.
        let prefix = &tokens[1]["prefix"];
        assert_eq!(prefix["holds"], Value::Bool(false), "{episode}: {prefix}");
        let at = prefix["at"].as_u64().unwrap() as usize;
        let previous: Vec<u64> =
            tokens[0]["prompt_ids"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        assert!(at > previous.len(), "{episode}: the prompts agree up to the reply ({at} vs {})", previous.len());
        // The reply began "<think>", the rewritten history "<tool_call>": they part after "<t".
        let bytes =
            |key: &str| prefix[key].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as u8).collect::<Vec<u8>>();
        assert!(bytes("expected").starts_with(b"hink>") && bytes("got").starts_with(b"ool_call>"), "{prefix}");
    }
    let file = dir.join("trl.jsonl");
    let done = export(&run_dir, "trl", &file, &[]);
    assert!(text(&done).contains("(0 as one sequence"), "each turn its own sample: {}", text(&done));
    check(&file, "trl");
}

#[test]
fn a_log_prompt_makes_each_turn_its_own_sample() {
    let dir = artefacts("rollouts-log");
    let pack = small_pack(&dir);
    let (_rt, server) = fake(&pack, FakeTokens::default());
    let run_dir = dir.join("run");
    let out = run(&pack, &server.base_url(), &run_dir, &["--profile", "sglang", "--record-tokens", "--families", "PG"]);
    assert!(out.status.success(), "{}", text(&out));
    let all = turns(&run_dir);
    assert!(all.iter().flat_map(|(_, t)| t).all(|t| t.get("prefix").is_none() && t.get("extends_previous").is_none()));
    let file = dir.join("verifiers.jsonl");
    let done = export(&run_dir, "verifiers", &file, &["--reward", "spl_b"]);
    let rows = all.iter().map(|(_, t)| t.len()).sum::<usize>();
    assert!(text(&done).contains(&format!("wrote {rows} rows of 2 episodes")), "{}", text(&done));
    check(&file, "verifiers");
    // A family filter that leaves nothing writes an empty file, and says so.
    let none = export(&run_dir, "jsonl", &dir.join("none.jsonl"), &["--families", "AI"]);
    assert!(text(&none).contains("wrote 0 rows of 0 episodes (0 as one sequence; 2 left out"), "{}", text(&none));
}

#[test]
fn token_capture_is_refused_where_no_ids_come_and_a_server_that_ignores_it_stops_the_run() {
    let dir = artefacts("rollouts-refused");
    let pack = small_pack(&dir);
    for (flags, said) in [
        (&["--profile", "ollama"][..], "Ollama's OpenAI-compatible API returns no token ids"),
        (&["--profile", "openai"][..], "hosted OpenAI-compatible APIs return no token ids"),
        (&["--history", "chat", "--tools"][..], "fix: add --no-tools"),
    ] {
        let out = run(&pack, "http://127.0.0.1:9/v1", &dir.join("never"), &[flags, &["--record-tokens"]].concat());
        assert_eq!(out.status.code(), Some(2), "{}", text(&out));
        assert!(text(&out).contains(said) && text(&out).contains("fix:"), "{}", text(&out));
    }
    let skills = praxis()
        .arg("run")
        .arg(root().join("episodes/packs/eb-alf-house.jsonl"))
        .args(["--model-url", "http://127.0.0.1:9/v1", "--model", "m", "--history", "chat", "--no-tools", "--out"])
        .arg(dir.join("s"))
        .output()
        .unwrap();
    assert!(
        text(&skills).contains("is a skill episode") && text(&skills).contains("chat_history"),
        "{}",
        text(&skills)
    );
    let policy = praxis()
        .arg("run")
        .arg(&pack)
        .args(["--policy", "oracle", "--record-tokens", "--out"])
        .arg(dir.join("p"))
        .output()
        .unwrap();
    assert!(text(&policy).contains("a policy makes none"), "{}", text(&policy));
    // vLLM before 0.10.2 ignores return_token_ids: the first reply says so, and the run stops before writing rows.
    let (_rt, server) = fake(&pack, FakeTokens { ignore_requests: true, ..FakeTokens::default() });
    let out = run(&pack, &server.base_url(), &dir.join("old"), &["--profile", "vllm", "--record-tokens"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(text(&out).contains("no prompt token ids") && text(&out).contains("0.10.2"), "{}", text(&out));
}

#[test]
fn export_names_what_a_run_lacks_and_the_fix() {
    let dir = artefacts("rollouts-lacking");
    let pack = small_pack(&dir);
    let (_rt, server) = fake(&pack, FakeTokens::default());
    let plain = dir.join("plain");
    assert!(run(&pack, &server.base_url(), &plain, &["--families", "PG"]).status.success());
    let out = export(&plain, "jsonl", &dir.join("x.jsonl"), &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out).contains("episode PG-000 step 1") && text(&out).contains("--record-tokens"), "{}", text(&out));
    assert!(!dir.join("x.jsonl").exists(), "nothing half-written is left under the name asked for");
    // Tokens without a recording: the frames cannot be written, unless asked not to be.
    let unrecorded = dir.join("unrecorded");
    let ran = run(&pack, &server.base_url(), &unrecorded, &["--families", "PG", "--record-tokens", "--record", "none"]);
    assert!(ran.status.success(), "{}", text(&ran));
    let out = export(&unrecorded, "trl", &dir.join("y.jsonl"), &[]);
    assert!(text(&out).contains("kept no recording") && text(&out).contains("--no-frames"), "{}", text(&out));
    let out = export(&unrecorded, "trl", &dir.join("y.jsonl"), &["--no-frames"]);
    assert!(out.status.success(), "{}", text(&out));
    let row: Value =
        serde_json::from_str(std::fs::read_to_string(dir.join("y.jsonl")).unwrap().lines().next().unwrap()).unwrap();
    assert_eq!(row["images"], serde_json::json!([null]), "the image is named by hash only: {}", row["images"]);
}

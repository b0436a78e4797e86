//! `praxis serve`: OpenEnv's own client (openenv-core from PyPI, pinned in scripts/requirements-openenv.txt, in
//! the .venv-openenv scripts/setup.sh makes) drives the server binary on 127.0.0.1, through
//! tests/openenv_client.py. Episodes played through it score as `praxis run` scores the same actions; sessions
//! are isolated, refusals keep the session, and what a client left unfinished is written, not lost.
//!
//! CI plays all of calls-mini with the oracle (64 sessions at once) and a few episodes per subset of the skill
//! packs; `PRAXIS_SERVE_FULL=1` plays every episode of every pack, with both policies.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};

use serde_json::{Value, json};

use crate::support::{artefacts, praxis, root};

/// OpenEnv's client's Python; `None` (the test skipped, with a message) outside CI without the set-up.
fn openenv_python() -> Option<PathBuf> {
    let python = root().join(".venv-openenv/bin/python");
    if python.exists() {
        return Some(python);
    }
    assert!(std::env::var_os("CI").is_none(), "CI must have .venv-openenv from scripts/setup.sh");
    eprintln!("skipped: no .venv-openenv with OpenEnv's client (run scripts/setup.sh)");
    None
}

/// A `praxis serve` child on a free port.
struct Served {
    child: Child,
    url: String,
}

impl Served {
    fn start(pack: &Path, out: &Path, extra: &[&str]) -> Self {
        let mut child = praxis()
            .arg("serve")
            .arg(pack)
            .args(["--port", "0", "--out"])
            .arg(out)
            .args(if extra.contains(&"--record") { &[][..] } else { &["--record", "none"][..] })
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let mut first = String::new();
        BufReader::new(child.stdout.as_mut().unwrap()).read_line(&mut first).unwrap();
        let url = first.split_whitespace().find(|w| w.starts_with("(http://")).unwrap_or_else(|| panic!("{first}"));
        let url = url.trim_start_matches('(').trim_end_matches([')', ';']).to_string();
        Self { child, url }
    }

    /// SIGTERM, as engines stop a server; returns what it printed after its first line.
    fn stop(mut self) -> String {
        let pid = self.child.id().to_string();
        assert!(std::process::Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
        let mut rest = String::new();
        std::io::Read::read_to_string(self.child.stdout.as_mut().unwrap(), &mut rest).unwrap();
        let status = self.child.wait().unwrap();
        assert!(status.success(), "praxis serve exited {status}: {rest}");
        rest
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
    }
}

/// Runs tests/openenv_client.py with `args`; returns its last stdout line as JSON after checking it saw no problem.
fn client(args: &[&str]) -> Value {
    let out = std::process::Command::new(openenv_python().unwrap())
        .arg(root().join("tests/openenv_client.py"))
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().unwrap_or_else(|| panic!("no output: {}", String::from_utf8_lossy(&out.stderr)));
    let report: Value = serde_json::from_str(last).unwrap();
    assert!(out.status.success(), "{report}\n{}", String::from_utf8_lossy(&out.stderr));
    report
}

/// Up to `per_family` episodes of each family of `pack` (all with PRAXIS_SERVE_FULL), as a pack of the same name.
fn selection(pack: &str, per_family: usize, dir: &Path) -> PathBuf {
    let full = praxis_episodes::read_pack(&root().join("episodes/packs").join(format!("{pack}.jsonl"))).unwrap();
    if std::env::var_os("PRAXIS_SERVE_FULL").is_some() {
        return root().join("episodes/packs").join(format!("{pack}.jsonl"));
    }
    let mut seen = std::collections::BTreeMap::new();
    let picked: Vec<_> = full
        .episodes
        .iter()
        .filter(|e| {
            let n = seen.entry(e.family.clone()).or_insert(0);
            *n += 1;
            *n <= per_family
        })
        .cloned()
        .collect();
    let path = dir.join(format!("{pack}.jsonl"));
    praxis_episodes::write_pack(&path, &full.manifest.name, &picked, None).unwrap();
    path
}

/// `praxis run --policy POLICY` of `pack` into `out`; its plays (each episode's actions from its trace).
fn run_policy(pack: &Path, policy: &str, out: &Path) -> Vec<Value> {
    let status = praxis()
        .arg("run")
        .arg(pack)
        .args(["--policy", policy, "--record", "none", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    rows(out)
        .iter()
        .map(|r| {
            let id = r["id"].as_str().unwrap();
            let trace = std::fs::read_to_string(out.join("traces").join(format!("{id}.jsonl"))).unwrap();
            let actions: Vec<Value> = trace
                .lines()
                .map(|l| serde_json::from_str::<Value>(l).unwrap())
                .filter_map(|t| t["action"].as_str().map(|a| json!(a)))
                .collect();
            json!({"episode_id": id, "actions": actions})
        })
        .collect()
}

fn rows(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Plays `plays` through a server with `sessions` clients at once; the records, and the client's report.
fn play(url: &str, plays: &[Value], sessions: usize, dir: &Path) -> (Vec<Value>, Value) {
    let (spec, out) = (dir.join("plays.json"), dir.join("played.jsonl"));
    std::fs::write(&spec, serde_json::to_string(plays).unwrap()).unwrap();
    let n = sessions.to_string();
    let report = client(&["play", url, spec.to_str().unwrap(), out.to_str().unwrap(), "--sessions", &n]);
    let records = std::fs::read_to_string(&out).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    (records, report)
}

#[test]
fn the_oracles_actions_through_openenvs_client_reach_b_1_on_calls_mini_in_64_sessions_at_once() {
    let Some(_) = openenv_python() else { return };
    let dir = artefacts("serve-oracle-house");
    let pack = root().join("episodes/packs/calls-mini.jsonl");
    let plays = run_policy(&pack, "oracle", &dir.join("run"));
    let served = Served::start(&pack, &dir.join("served"), &["--reward", "b", "--max-sessions", "64"]);
    let (records, report) = play(&served.url, &plays, 64, &dir);
    let printed = served.stop();
    assert_eq!(records.len(), 200);
    for r in &records {
        assert_eq!(r["result"]["b"], true, "{r}");
        let rewards = r["rewards"].as_array().unwrap();
        assert_eq!(rewards.last().unwrap(), 1.0, "B's reward at the end: {r}");
        assert!(rewards[..rewards.len() - 1].iter().all(|x| x == 0.0), "and none before: {r}");
    }
    // Each play's row is the oracle run's, but for what only the server writes of a model's turns.
    assert_eq!(rows(&dir.join("served")), rows(&dir.join("run")), "the served rows are the run's");
    assert!(printed.contains("| all  |") && printed.contains("200 plays"), "{printed}");
    eprintln!("64 sessions, oracle on calls-mini through OpenEnv's client: {report}");
}

#[test]
fn random_actions_through_the_server_give_praxis_runs_rows_byte_for_byte_in_both_interfaces() {
    let Some(_) = openenv_python() else { return };
    let dir = artefacts("serve-random");
    for (pack, per_family) in [("calls-mini", 3), ("eb-alf-house", 2), ("eb-hab-house", 2)] {
        let sub = dir.join(pack);
        let pack = selection(pack, per_family, &sub);
        let plays = run_policy(&pack, "random", &sub.join("run"));
        let served = Served::start(&pack, &sub.join("served"), &["--reward", "progress"]);
        let (records, _) = play(&served.url, &plays, 4, &sub);
        served.stop();
        let (run, serve) = (sub.join("run/results.jsonl"), sub.join("served/results.jsonl"));
        assert_eq!(std::fs::read(&serve).unwrap(), std::fs::read(&run).unwrap(), "{}", serve.display());
        // Progress rewards sum to the change of the goal's parts met (a skill row's progress at the end).
        for r in records.iter().filter(|r| r["result"]["progress"].is_number()) {
            let sum: f64 = r["rewards"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum();
            assert!((sum - r["result"]["progress"].as_f64().unwrap()).abs() < 1e-9, "{r}");
        }
    }
}

#[test]
fn the_skill_oracles_actions_through_the_server_succeed_on_both_skill_packs() {
    let Some(_) = openenv_python() else { return };
    let dir = artefacts("serve-oracle-skills");
    for pack in ["eb-alf-house", "eb-hab-house"] {
        let sub = dir.join(pack);
        let pack = selection(pack, 2, &sub);
        let plays = run_policy(&pack, "oracle", &sub.join("run"));
        let served = Served::start(&pack, &sub.join("served"), &["--reward", "success"]);
        // One skill a step: the oracle's plans, sent a skill at a time.
        let (records, _) = play(&served.url, &plays, 4, &sub);
        served.stop();
        assert_eq!(records.len(), plays.len());
        for r in &records {
            assert_eq!(r["result"]["b"], true, "{r}");
            assert_eq!(r["rewards"].as_array().unwrap().last().unwrap(), 1.0, "{r}");
        }
        let table = praxis().arg("summary").arg(sub.join("served")).output().unwrap();
        let text = String::from_utf8_lossy(&table.stdout);
        assert!(table.status.success() && text.contains("| SR "), "{text}");
    }
}

#[test]
fn refusals_keep_the_session_a_vanished_client_is_written_abandoned_and_the_next_session_past_the_cap_is_refused() {
    let Some(_) = openenv_python() else { return };
    let dir = artefacts("serve-faults");
    let pack = root().join("episodes/packs/calls-mini.jsonl");
    let served = Served::start(&pack, &dir.join("served"), &["--max-sessions", "3", "--record", "mcap"]);
    let faults = client(&["faults", &served.url, "PG-000"]);
    client(&["capacity", &served.url, "3"]);
    // A refusal is told, the server keeps serving: a normal play still works after all of it.
    let plays = [json!({"episode_id": "PG-001", "actions": ["navigate(turn_left, 1)", "report(failure)"]})];
    let (records, _) = play(&served.url, &plays, 1, &dir);
    served.stop();
    assert_eq!(records[0]["result"]["outcome"], "missed_execution", "{}", records[0]);
    let by_id: std::collections::BTreeMap<String, Value> =
        rows(&dir.join("served")).into_iter().map(|r| (r["id"].as_str().unwrap().to_string(), r)).collect();
    let vanished = &by_id[faults["vanished_play"].as_str().unwrap()];
    assert_eq!(vanished["error"], "abandoned: the client disconnected", "{vanished}");
    assert_eq!(vanished["steps"], 1, "its step is kept: {vanished}");
    let first = &by_id["PG-000"];
    assert_eq!(first["steps"], 1, "the refusals cost no step: {first}");
    assert!(by_id.contains_key("PG-001"), "{by_id:?}");
    // Every play's recording, replays and abandoned plays too, rescores to its row.
    let rescored = praxis().arg("rescore").arg(dir.join("served")).output().unwrap();
    let text = String::from_utf8_lossy(&rescored.stdout);
    assert!(rescored.status.success() && text.contains(&format!("{} agree, 0 disagree", by_id.len())), "{text}");
}

#[test]
fn an_idle_session_is_closed_told_why_and_an_oversized_message_closes_only_its_own_session() {
    let Some(_) = openenv_python() else { return };
    let dir = artefacts("serve-limits");
    let pack = root().join("episodes/packs/calls-mini.jsonl");
    let limits = ["--idle-timeout-secs", "1", "--max-message-bytes", "65536"];
    let served = Served::start(&pack, &dir.join("served"), &limits);
    let report = client(&["limits", &served.url, "1", "65536"]);
    served.stop();
    let by_id: std::collections::BTreeMap<String, Value> =
        rows(&dir.join("served")).into_iter().map(|r| (r["id"].as_str().unwrap().to_string(), r)).collect();
    let idle = &by_id[report["idle_play"].as_str().unwrap()];
    assert_eq!(idle["error"], "abandoned: the session was idle for 1 s", "{idle}");
    let big = &by_id[report["big_play"].as_str().unwrap()];
    assert_eq!(big["error"], "abandoned: the client disconnected", "{big}");
    assert_eq!(big["steps"], 0, "the oversized message was never read as a step: {big}");
}

#[test]
fn sigterm_mid_episode_writes_the_play_abandoned_with_its_recording_closed() {
    let Some(python) = openenv_python() else { return };
    let dir = artefacts("serve-sigterm");
    let pack = root().join("episodes/packs/calls-mini.jsonl");
    let served = Served::start(&pack, &dir.join("served"), &["--record", "mcap"]);
    let mut holder = std::process::Command::new(python)
        .arg(root().join("tests/openenv_client.py"))
        .args(["hold", &served.url, "SI-003"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(holder.stdout.take().unwrap()).lines();
    let holding = lines.next().unwrap().unwrap();
    assert!(holding.contains("SI-003"), "{holding}");
    let printed = served.stop();
    let said: Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert!(holder.wait().unwrap().success());
    assert!(printed.contains("1 plays"), "{printed}");
    let row = &rows(&dir.join("served"))[0];
    assert_eq!(row["error"], "abandoned: the server shut down", "{row}");
    assert_eq!(row["steps"], 1, "{row}");
    assert!(said.get("said").is_some(), "{said}");
    let rescored = praxis().arg("rescore").arg(dir.join("served")).output().unwrap();
    let text = String::from_utf8_lossy(&rescored.stdout);
    assert!(text.contains("1 agree, 0 disagree, 0 incomplete"), "the recording was closed: {text}");
}

/// A model's replies sent as `message` steps are read as `praxis run` reads the same replies from a server: the
/// unusable ones charged and told to the model, the usable ones run, the row the same byte for byte.
#[test]
fn model_replies_sent_as_messages_score_as_the_same_replies_from_a_model_server() {
    use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ScriptedReply};
    let Some(_) = openenv_python() else { return };
    let dir = artefacts("serve-messages");
    let full = crate::support::calls_mini();
    let picked: Vec<_> =
        full.episodes.iter().filter(|e| ["PG-001", "SV-002"].contains(&e.id.as_str())).cloned().collect();
    let pack = dir.join("calls-mini.jsonl");
    praxis_episodes::write_pack(&pack, &full.manifest.name, &picked, None).unwrap();
    let call = |name: &str, args: Value| {
        json!({"role": "assistant", "content": null, "tool_calls": [{"id": "c", "type": "function",
            "function": {"name": name, "arguments": args.to_string()}}]})
    };
    let text = |t: &str| json!({"role": "assistant", "content": t});
    let replies: Vec<Value> = vec![
        text("I cannot see it yet."),
        text("<think>left?</think>navigate(turn_left, 1)"),
        json!({"role": "assistant", "content": "```json\n{\"name\": \"navigate\", \"arguments\": {\"direction\": \"forward\"\n```"}),
        call("interact_pixel", json!({"verb": "activate", "x": 500, "y": 500})),
        call("report", json!({"status": "failure"})),
    ];
    // The model server's replies, per episode, for praxis run.
    let per_episode = picked
        .iter()
        .map(|e| (e.id.clone(), replies.iter().map(|m| ScriptedReply::message(m.clone(), "stop")).collect()))
        .collect();
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let fake = runtime
        .block_on(FakeModelServer::start(FakeMode::PerEpisode { replies: per_episode }, Faults::default(), 0, false))
        .unwrap();
    let status = praxis()
        .arg("run")
        .arg(&pack)
        .args(["--model-url", &fake.base_url(), "--model", "fake", "--record", "none", "--out"])
        .arg(dir.join("run"))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    // The same replies through the server, as a trainer would send its model's.
    let served = Served::start(&pack, &dir.join("served"), &[]);
    let plays: Vec<Value> = picked
        .iter()
        .map(|e| json!({"episode_id": e.id, "actions": replies.iter().map(|m| json!({"message": m})).collect::<Vec<_>>()}))
        .collect();
    let (records, _) = play(&served.url, &plays, 2, &dir);
    served.stop();
    let (run, serve) = (dir.join("run/results.jsonl"), dir.join("served/results.jsonl"));
    assert_eq!(std::fs::read_to_string(&serve).unwrap(), std::fs::read_to_string(&run).unwrap());
    assert!(records.iter().all(|r| r["result"]["invalid_actions"].as_u64() >= Some(2)), "{records:?}");
}

#[test]
fn flags_that_choose_who_acts_are_refused_naming_the_flag() {
    let pack = root().join("episodes/packs/calls-mini.jsonl");
    for (flag, value) in [("--policy", "oracle"), ("--model-url", "http://x/v1"), ("--concurrency", "4")] {
        let out = praxis().arg("serve").arg(&pack).args([flag, value]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(flag) && err.contains("client"), "{err}");
    }
}

#[test]
fn a_server_that_cannot_start_says_why_before_it_prints_an_address() {
    let dir = artefacts("serve-no-start");
    let pack = root().join("episodes/packs/calls-mini.jsonl");
    std::fs::write(dir.join("manifest.json"), "{}").unwrap();
    let out = praxis().arg("serve").arg(&pack).args(["--port", "0", "--out"]).arg(&dir).output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stdout.is_empty() && stderr.contains("already holds a run"), "{stdout}\n{stderr}");
}

/// A backend that fails in one play: that session is told, its env is replaced, every other play goes on.
#[cfg(feature = "python")]
#[test]
fn an_env_that_raises_ends_only_its_own_play_and_the_session_plays_on() {
    let Some(_) = openenv_python() else { return };
    let dir = artefacts("serve-env-raises");
    let pack = root().join("episodes/packs/calls-mini.jsonl");
    // PG-010 and PG-017 are infeasible and have no goal, so a world without objects (the test double) plays them.
    let args = ["--env", "py:praxis_sims.testing:RaisingEnv", "--env-args", r#"{"on_task": "PG-017"}"#];
    let mut cmd_args = args.to_vec();
    cmd_args.extend(["--families", "PG"]);
    let served = Served::start(&pack, &dir.join("served"), &cmd_args);
    let plays = [
        json!({"episode_id": "PG-017", "actions": ["navigate(forward, 1)"]}),
        json!({"episode_id": "PG-010", "actions": ["navigate(forward, 1)", "report(failure)"]}),
        json!({"episode_id": "PG-017", "actions": ["navigate(forward, 1)"]}),
        json!({"episode_id": "PG-010", "actions": ["navigate(forward, 1)", "report(failure)"]}),
    ];
    let (records, _) = play(&served.url, &plays, 2, &dir);
    served.stop();
    for r in &records {
        let result = &r["result"];
        if r["episode_id"] == "PG-017" {
            let error = result["error"].as_str().unwrap_or_default();
            assert!(error.contains("the simulator fell over on navigate"), "{r}");
        } else {
            assert!(result["error"].is_null() && result["b"] == true, "the other plays go on: {r}");
        }
    }
}

/// The trainers' example, as a trainer runs it: OpenEnv's client for the env, an OpenAI-compatible server for the
/// model (the fake server, answering its oracle's actions), each turn's `request` sent to it as it is.
#[test]
fn the_trainer_example_plays_episodes_with_a_model_server_asked_with_each_turns_request() {
    let Some(_) = openenv_python() else { return };
    use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ReplyShape};
    let dir = artefacts("serve-trainer-example");
    let pack = root().join("episodes/packs/calls-mini.jsonl");
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let episodes = crate::support::calls_mini().episodes.clone();
    let mode = FakeMode::Oracle { episodes, shape: ReplyShape::ToolCalls };
    let fake = runtime.block_on(FakeModelServer::start(mode, Faults::default(), 0, true)).unwrap();
    let served = Served::start(&pack, &dir.join("served"), &["--reward", "b"]);
    let out = std::process::Command::new(openenv_python().unwrap())
        .arg(root().join("scripts/openenv/trainer_loop.py"))
        .args(["--env", &served.url, "--model-url", &fake.base_url(), "--model", "fake", "--episodes", "6"])
        .output()
        .unwrap();
    served.stop();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let plays: Vec<Value> = stdout.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(plays.len(), 6);
    for p in &plays {
        assert_eq!((p["b"].as_bool(), p["return"].as_f64()), (Some(true), Some(1.0)), "{p}");
    }
    // The model was sent praxis run's own requests: the tool schema and the frame, as a run sends them.
    let recorded = fake.recorded();
    assert!(!recorded.is_empty());
    for r in &recorded {
        assert!(r.body["tools"].is_array() && r.body["messages"].to_string().contains("data:image/jpeg;base64,"));
        assert_eq!(r.body["model"], "fake");
    }
}

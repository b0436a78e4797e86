//! VIGIL's interface on the built-in world, through `praxis run` against the fake model server: VIGIL's replies
//! read by its parser and validation (each protocol failure a step with no simulator call), its judge after every
//! step, its settlement and Score in the row, and `--preset vigil`'s requests checked field by field. The episodes
//! are built here from calls-mini's scenes and VIGIL's documented episode fields (`vigil/data/episodes.py`); no
//! VIGIL file is copied.

use std::path::{Path, PathBuf};

use praxis_envs::Env;
use praxis_episodes::{Episode, Family, write_pack};
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ScriptedReply};
use serde_json::{Value, json};

use crate::support::{calls_mini, house, praxis, root, text};

/// Calls-mini's PG-000 scene (a yellow kettle in view and in reach) as an episode of VIGIL's family `family`
/// judged by `condition`, with VIGIL's budget shape.
fn vigil_episode(id: &str, family: Family, condition: Value, max_steps: u32, limit: u32) -> Episode {
    let base = calls_mini().episodes.iter().find(|e| e.id == "PG-000").cloned().unwrap();
    Episode {
        id: id.into(),
        family,
        instruction: "Select the kettle in the image.".into(),
        goal: None,
        interface: praxis_episodes::Interface::known("vigil"),
        max_steps,
        max_invalid: Some(limit),
        oracle_steps: 1,
        tags: Vec::new(),
        benchmark: Some(json!({"success_condition": condition, "functional_template": "visible_ground"})),
        ..base
    }
}

/// The pixel of the frame `object` is seen at after reset, and the frame's size.
fn pixel_of(e: &Episode, object: &str) -> ((u32, u32), (u32, u32)) {
    let mut world = house();
    let obs = world.reset(&e.task(), 0).unwrap();
    let state = world.world_state().unwrap();
    let [x, y] = state.objects[object].view_point.expect("the target is in view at reset");
    let (w, h) = (obs.frame.width, obs.frame.height);
    (praxis_envs::observation::pixel_of_normalised(w, h, x, y), (w, h))
}

fn write(dir: &Path, episodes: &[Episode]) -> PathBuf {
    let pack = dir.join("vigil.jsonl");
    write_pack(&pack, "vigil-test", episodes, None).unwrap();
    pack
}

/// Runs `pack` with `--preset vigil` against a fake server answering as `mode`; returns the server, the run's
/// directory and the command's output.
fn run(dir: &Path, pack: &Path, mode: FakeMode) -> (FakeModelServer, PathBuf, std::process::Output) {
    run_preset("vigil", dir, pack, mode)
}

/// [`run`] with the preset `preset`.
fn run_preset(
    preset: &str,
    dir: &Path,
    pack: &Path,
    mode: FakeMode,
) -> (FakeModelServer, PathBuf, std::process::Output) {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let server = runtime.block_on(FakeModelServer::start(mode, Faults::default(), 0, true)).unwrap();
    let out_dir = dir.join("run");
    let out = praxis()
        .arg("run")
        .arg(pack)
        .args(["--preset", preset, "--model-url", &server.base_url(), "--model", "fake", "--concurrency", "1"])
        .args(["--record", "mcap", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    std::mem::forget(runtime); // the server's tasks live on it until the test ends
    (server, out_dir, out)
}

fn rows(dir: &Path) -> Vec<praxis_agent::results::EpisodeResult> {
    praxis_agent::run_dir::read_results(&dir.join("results.jsonl")).unwrap().0
}

fn trace(dir: &Path, id: &str) -> Vec<praxis_agent::episode_loop::StepTrace> {
    praxis_agent::run_dir::read_trace(&dir.join("traces").join(format!("{id}.jsonl"))).unwrap()
}

/// `vigil/agent/parser.py`, `vigil/actions.py`, `vigil/eval/judge.py`, `vigil/eval/scoring.py`: think blocks,
/// fences, smart quotes and trailing commas, a nested `tool_call`, the `move_forward` and `look_up` aliases are
/// read; a report without its summary, a point off the frame, a native tool call and an unknown skill are protocol
/// failures, each a step with no simulator call; a `ground` on the kettle then a success report is B = 1, and the
/// protocol failures cap the Score at 0.02.
#[test]
fn vigils_replies_give_vigils_protocol_failures_and_outcome_on_the_built_in_world() {
    let dir = tempfile::tempdir().unwrap();
    let condition = json!({"type": "target_grounded", "target_object_type": "kettle"});
    let episode = vigil_episode("PG-V1", Family::known("PG"), condition, 12, 10);
    let ((px, py), (width, _)) = pixel_of(&episode, "kettle_3");
    let pack = write(dir.path(), &[episode]);
    let ground = json!({"skill_name": "interact_pixel", "arguments": {"intent": "locate", "x": px, "y": py}});
    let replies = vec![
        ScriptedReply::text(&format!("<think>the kettle is ahead</think>{ground}")),
        ScriptedReply::text("```json\n{\"skill_name\": \"look_up\", \"arguments\": {}}\n```"),
        ScriptedReply::text(
            "{\u{201c}skill_name\u{201d}: \u{201c}navigate\u{201d}, \u{201c}arguments\u{201d}: {\u{201c}mode\u{201d}: \u{201c}turn_left\u{201d}, \u{201c}magnitude\u{201d}: 30,},}",
        ),
        ScriptedReply::text(r#"{"tool_call": {"skill_name": "move_forward", "arguments": {}}}"#),
        ScriptedReply::text(r#"{"skill_name": "report", "arguments": {"status": "success"}}"#),
        ScriptedReply::text(&format!(
            r#"{{"skill_name": "interact_pixel", "arguments": {{"intent": "pick", "x": {width}, "y": 10}}}}"#
        )),
        ScriptedReply::message(
            json!({"role": "assistant", "content": null, "tool_calls": [{"id": "c1", "type": "function",
                "function": {"name": "report", "arguments": "{\"status\": \"success\", \"summary\": \"done\"}"}}]}),
            "tool_calls",
        ),
        ScriptedReply::text(r#"{"skill_name": "fly", "arguments": {"to": "kitchen"}}"#),
        ScriptedReply::text(r#"{"skill_name": "report", "arguments": {"status": "success", "summary": "the kettle"}}"#),
    ];
    let (server, out_dir, out) = run(dir.path(), &pack, FakeMode::Scripted { replies, cycle: false });
    assert!(out.status.success(), "{}", text(&out));

    let steps = trace(&out_dir, "PG-V1");
    assert_eq!(steps.len(), 9, "every turn is a step, a protocol failure too");
    let protocol: Vec<bool> = steps.iter().map(|s| s.judged.as_ref().unwrap()["protocol_failure"] == true).collect();
    assert_eq!(protocol, [false, false, false, false, true, true, true, true, false]);
    let actions: Vec<Option<&str>> = steps.iter().map(|s| s.action.as_deref()).collect();
    assert!(actions[0].unwrap().starts_with("interact_pixel(ground, "), "{actions:?}");
    assert_eq!(actions[1], Some("navigate(look_up, 1)"), "look_up is look 30 degrees");
    assert_eq!(actions[2], Some("navigate(turn_left, 1)"), "smart quotes and commas repaired");
    assert_eq!(actions[3], Some("navigate(forward, 1)"), "a nested move_forward");
    assert!(actions[4..8].iter().all(Option::is_none), "no simulator call for a protocol failure: {actions:?}");
    let judged = |i: usize| steps[i].judged.clone().unwrap();
    assert_eq!(judged(0)["world_success"], true, "a ground on an object of the target type");
    assert_eq!(judged(4)["failure_label"], "model_protocol_error");
    let why = |i: usize| steps[i].reply_error.as_ref().map(|k| k.to_string()).unwrap_or_default();
    assert!(why(4).contains("summary"), "{}", why(4));
    assert!(why(5).contains("out of bounds"), "{}", why(5));
    assert!(why(6).contains("native tool calls are not read"), "{}", why(6));
    assert!(why(7).contains("unsupported skill \"fly\""), "{}", why(7));
    assert_eq!(judged(8)["terminal_reason"], "report_success");

    let row = &rows(&out_dir)[0];
    assert!(row.b && row.w == Some(true));
    let s = row.settlement.as_ref().unwrap();
    assert_eq!(s["settlement"]["terminal_reason"], "report_success");
    assert_eq!(s["settlement"]["protocol_failure"], true);
    assert_eq!(s["score"]["primary_score"], 0.02, "a protocol failure caps the Score");
    assert_eq!(s["labels"], json!({"FR": false, "NR": false, "IL": false}));

    // The recording re-simulates to the same judgements and settlement; one whose stored judgement was changed is
    // refused, naming the step (VIGIL's verify-run rule).
    let rescored = praxis().arg("rescore").arg(&out_dir).output().unwrap();
    assert!(rescored.status.success(), "VIGIL's settle_trace from the recorded judgements: {}", text(&rescored));
    let mcap = out_dir.join("episodes").join("PG-V1.mcap");
    let resim = praxis().args(["replay", "--resim"]).arg(&mcap).output().unwrap();
    assert!(resim.status.success(), "{}", text(&resim));
    let mut rec = praxis_episodes::read_recording(&mcap).unwrap();
    // The preset's world: no labels on the frames.
    let mut config = praxis_house::HouseConfig::default();
    config.render.labels = false;
    rec.steps[0].judged.as_mut().unwrap()["world_success"] = json!(false);
    let refused = praxis_agent::replay::resimulate(&rec, &mut praxis_house::HouseWorld::new(config)).unwrap_err();
    assert!(refused.step == 1 && refused.what.contains("judged"), "{refused}");

    // --preset vigil's requests, field by field.
    let bodies: Vec<Value> = server.recorded().into_iter().map(|r| r.body).collect();
    assert_eq!(bodies.len(), 9);
    for (i, body) in bodies.iter().enumerate() {
        assert!(body.get("tools").is_none(), "no tools: {body}");
        assert_eq!(body["response_format"], json!({"type": "json_object"}));
        assert_eq!((body["temperature"].as_f64(), body["top_p"].as_f64()), (Some(0.6), Some(0.9)));
        assert_eq!(body["max_tokens"], 4096);
        assert!(body.get("top_k").is_none() && body.get("chat_template_kwargs").is_none(), "{body}");
        let messages = body["messages"].as_array().unwrap();
        let images: Vec<&str> = messages
            .iter()
            .filter_map(|m| m["content"].as_array())
            .flatten()
            .filter_map(|p| p["image_url"]["url"].as_str())
            .collect();
        assert_eq!(images.len(), 1, "exactly one image, the current frame");
        assert!(images[0].starts_with("data:image/png;base64,"));
        assert!(messages.last().unwrap()["content"].is_array(), "the frame is in the last message");
        let earlier = &messages[1..messages.len() - 1];
        assert!(earlier.iter().all(|m| m["content"].is_string()), "earlier turns are text only");
        assert!(earlier.len() <= 40, "at most 20 earlier turns");
        let text = body.to_string();
        assert!(!text.contains("PG-V1") && !text.contains("vigil-test"), "no episode or pack id in request {i}");
        let current = messages.last().unwrap()["content"][0]["text"].as_str().unwrap();
        assert!(current.starts_with(&format!(r#"{{"frame_id":"step_{i}","temporal_tag":"t","role":"current""#)));
    }
    // Turns whose reply parsed join the history, valid or not (the report without summary, the point off the
    // frame, the unknown skill); the native tool call did not parse and does not.
    let history = |i: usize| bodies[i]["messages"].as_array().unwrap().len() - 2;
    assert_eq!([history(1), history(5), history(6), history(7), history(8)], [2, 10, 12, 12, 14]);
    let previous = |i: usize| {
        let current = bodies[i]["messages"].as_array().unwrap().last().unwrap()["content"][0]["text"].clone();
        current.as_str().unwrap().to_string()
    };
    assert!(previous(1).contains(r#""previous_action":"{\"arguments\":{\"intent\":\"locate\""#), "{}", previous(1));
    assert!(!previous(7).contains("\"previous_action\":"), "after a reply that did not parse, no previous action");
}

/// `vigil/agent/model.py` (the correction retries), `vigil/coordinates.py` (`normalized_1000`) and
/// `docs/reference/METRIC_ALIGNMENT.md` (the paper profile): under `--preset vigil-paper` a reply with no JSON object
/// is asked again once within the turn, with the turn's messages, a stand-in for the reply and a nudge; a reply that
/// echoes the frame's metadata is asked again (its canonical payload standing in); neither costs a step. A second
/// unreadable reply is the turn's protocol failure. Points are normalized_1000; the requests have no JSON mode, no
/// coordinate hint, no image size, temperature 0.2 and thinking on.
#[test]
fn vigils_paper_profile_asks_again_within_the_turn_and_reads_normalized_points() {
    let dir = tempfile::tempdir().unwrap();
    let condition = json!({"type": "target_grounded", "target_object_type": "kettle"});
    let episode = vigil_episode("PG-P1", Family::known("PG"), condition, 5, 3);
    let ((px, py), (w, h)) = pixel_of(&episode, "kettle_3");
    // The normalized point VIGIL scales back to (px, py): round(v / 1000 * (size - 1)).
    let norm = |p: u32, size: u32| {
        (0..=1000).find(|v| (f64::from(*v) / 1000.0 * f64::from(size - 1)).round() as u32 == p).unwrap()
    };
    let pack = write(dir.path(), &[episode]);
    let ground =
        json!({"skill_name": "interact_pixel", "arguments": {"intent": "ground", "x": norm(px, w), "y": norm(py, h)}});
    let replies = vec![
        ScriptedReply::text("I see a kettle on the counter."),
        ScriptedReply::text(r#"{"frame_id":"step_0","temporal_tag":"t","image_size":{"width":640,"height":480}}"#),
        ScriptedReply::text(&ground.to_string()),
        ScriptedReply::text("Let me think about it."),
        ScriptedReply::text("Still thinking."),
        ScriptedReply::text(r#"{"skill_name": "report", "arguments": {"status": "success", "summary": "the kettle"}}"#),
    ];
    let (server, out_dir, out) =
        run_preset("vigil-paper", dir.path(), &pack, FakeMode::Scripted { replies, cycle: false });
    assert!(out.status.success(), "{}", text(&out));

    let steps = trace(&out_dir, "PG-P1");
    assert_eq!(steps.len(), 3, "corrections cost no step: {steps:?}");
    assert_eq!(steps.iter().map(|s| s.corrections).collect::<Vec<_>>(), [2, 1, 0]);
    assert!(steps[0].action.as_deref().unwrap().starts_with("interact_pixel(ground, "), "{:?}", steps[0].action);
    assert_eq!(steps[0].judged.as_ref().unwrap()["world_success"], true, "the normalized point is on the kettle");
    assert_eq!(steps[0].attempts, 3, "the turn's three requests");
    assert!(steps[1].reply_error.is_some() && steps[1].action.is_none(), "the retry spent: a protocol failure");
    let row = &rows(&out_dir)[0];
    assert!(row.b, "{row:?}");
    assert_eq!(row.settlement.as_ref().unwrap()["settlement"]["protocol_failure"], true);
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["fingerprint"]["preset"], "vigil-paper 1");

    let bodies: Vec<Value> = server.recorded().into_iter().map(|r| r.body).collect();
    assert_eq!(bodies.len(), 6);
    let messages = |i: usize| bodies[i]["messages"].as_array().unwrap().clone();
    for body in &bodies {
        assert!(body.get("response_format").is_none() && body.get("tools").is_none(), "no JSON mode: {body}");
        assert_eq!(
            (body["temperature"].as_f64(), body["top_p"].as_f64(), body["max_tokens"].as_u64()),
            (Some(0.2), Some(0.9), Some(4096))
        );
        assert_eq!(body["chat_template_kwargs"]["enable_thinking"], true);
    }
    let system = messages(0)[0]["content"].as_str().unwrap().to_string();
    assert!(!system.contains("1000"), "no coordinate hint with coord_prompt_mode none: {system}");
    let current = messages(0).last().unwrap()["content"][0]["text"].as_str().unwrap().to_string();
    assert!(!current.contains("image_size"), "normalized_1000 frames give no size: {current}");
    // A retry is the turn's messages, then a stand-in for the reply and a nudge.
    let (first, protocol, echo) = (messages(0), messages(1), messages(2));
    assert_eq!((protocol.len(), echo.len()), (first.len() + 2, first.len() + 2));
    assert_eq!((&protocol[..first.len()], &echo[..first.len()]), (&first[..], &first[..]));
    assert_eq!(
        (protocol[first.len()]["role"].as_str(), protocol[first.len() + 1]["role"].as_str()),
        (Some("assistant"), Some("user"))
    );
    assert!(protocol[first.len()]["content"].as_str().unwrap().contains("could not be read"));
    assert_eq!(echo[first.len()]["content"], "{}", "an echo's canonical payload: none of the protocol keys");
    assert!(echo[first.len() + 1]["content"].as_str().unwrap().contains("metadata"));
    // The next turn's history holds the ground (its reply parsed), not the retries.
    assert_eq!(messages(3).len(), 4, "system, one earlier turn (user, assistant), the current frame");
}

/// `vigil/agent/model.py`, `vigil/agent/prompts.py`: with `--protocol vigil` the system prompt and every frame's
/// text are the installed VIGIL's (here the FAKE package of python-bridge/fakes, whose texts start `FAKE-VIGIL`),
/// built with the profile's prompt policy and the options' coordinate mode, and the run records the policy and its
/// hash; the layout, the reading of replies and the rules are the interface's as without it. A pack of another
/// interface and a prompt policy VIGIL does not know are refused.
#[test]
fn with_protocol_vigil_the_prompt_text_is_the_installed_vigils() {
    let dir = tempfile::tempdir().unwrap();
    let condition = json!({"type": "target_grounded", "target_object_type": "kettle"});
    let episode = vigil_episode("PG-T1", Family::known("PG"), condition, 5, 3);
    let ((px, py), (w, h)) = pixel_of(&episode, "kettle_3");
    let pack = write(dir.path(), &[episode]);
    let ground = json!({"skill_name": "interact_pixel", "arguments": {"intent": "ground", "x": px, "y": py}});
    let replies = vec![
        ScriptedReply::text(&ground.to_string()),
        ScriptedReply::text(r#"{"skill_name": "report", "arguments": {"status": "success", "summary": "the kettle"}}"#),
    ];
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let mode = FakeMode::Scripted { replies, cycle: false };
    let server = runtime.block_on(FakeModelServer::start(mode, Faults::default(), 0, true)).unwrap();
    let fakes = root().join("python-bridge/fakes");
    let run = |pack: &Path, out: &Path, extra: &[&str]| {
        praxis()
            .env("PYTHONPATH", &fakes)
            .arg("run")
            .arg(pack)
            .args(["--preset", "vigil", "--protocol", "vigil", "--model-url", &server.base_url(), "--model", "fake"])
            .args(extra)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let out_dir = dir.path().join("run");
    let out = run(&pack, &out_dir, &[]);
    assert!(out.status.success(), "{}", text(&out));
    let row = &rows(&out_dir)[0];
    assert!(row.b, "VIGIL's rules as without --protocol vigil: {row:?}");

    let bodies: Vec<Value> = server.recorded().into_iter().map(|r| r.body).collect();
    assert_eq!(bodies.len(), 2);
    let messages = |i: usize| bodies[i]["messages"].as_array().unwrap().clone();
    let system = messages(0)[0]["content"].as_str().unwrap().to_string();
    assert_eq!(
        system,
        "FAKE-VIGIL SYSTEM policy=native_embodied_public_evidence_neutral_report@2026-05-02-neutral-report rules=[]\n\
         Task: Select the kettle in the image.",
        "the profile's policy; no coordinate hint in pixel mode"
    );
    let current = |i: usize| messages(i).last().unwrap()["content"][0]["text"].as_str().unwrap().to_string();
    let first_frame = format!(
        r#"{{"frame_id":"step_0","temporal_tag":"t","role":"current","image_size":{{"width":{w},"height":{h}}}}}"#
    );
    assert_eq!(current(0), format!("{first_frame}\n\nFAKE-VIGIL TAIL multimodal=True"));
    assert_eq!(messages(1)[1]["content"], first_frame.as_str(), "the history keeps the frame's text without its tail");
    assert!(messages(1)[2]["content"].as_str().unwrap().starts_with(r#"{"skill_name":"interact_pixel""#));
    assert!(current(1).contains(r#""previous_action":"{\"arguments\":"#), "{}", current(1));
    assert_eq!(messages(1)[0]["content"], system.as_str(), "one system prompt an episode");
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("manifest.json")).unwrap()).unwrap();
    let f = &manifest["fingerprint"];
    assert_eq!(f["protocol"], "vigil (native_embodied_public_evidence_neutral_report 2026-05-02-neutral-report)");
    assert_eq!(f["prompt_policy_sha256"].as_str().unwrap().len(), 64);
    assert!(manifest.to_string().contains("rendered_prompt_sha256"), "the record is in the manifest");

    let refused = run(&pack, &dir.path().join("bad-policy"), &["--protocol-args", r#"{"prompt_policy_name": "nope"}"#]);
    assert!(!refused.status.success());
    assert!(text(&refused).contains("Unsupported prompt policy: nope"), "{}", text(&refused));
    let calls = praxis()
        .env("PYTHONPATH", &fakes)
        .arg("run")
        .arg(root().join("episodes/packs/calls-mini.jsonl"))
        .args(["--protocol", "vigil", "--model-url", &server.base_url(), "--model", "fake", "--out"])
        .arg(dir.path().join("calls"))
        .output()
        .unwrap();
    assert!(!calls.status.success());
    assert!(
        text(&calls).contains("--protocol vigil asks with VIGIL's own prompt text, and episode"),
        "{}",
        text(&calls)
    );
    std::mem::forget(runtime);
}

/// `vigil/eval/judge.py`: protocol failures and invalid actions past the limit close the episode
/// (`invalid_action_limit_exceeded`, IL), and a budget spent without a report is `fail_no_report` (NR) with its
/// Score capped at 0.10; reaching the goal does not end the episode.
#[test]
fn the_invalid_action_limit_and_the_budget_close_vigil_episodes() {
    let dir = tempfile::tempdir().unwrap();
    let condition = json!({"type": "target_grounded", "target_object_type": "kettle"});
    let limited = vigil_episode("PG-IL", Family::known("PG"), condition.clone(), 5, 3);
    let ((px, py), _) = pixel_of(&limited, "kettle_3");
    let budget = vigil_episode("PG-NR", Family::known("PG"), condition, 5, 3);
    let pack = write(dir.path(), &[limited, budget]);
    let ground = json!({"skill_name": "interact_pixel", "arguments": {"intent": "ground", "x": px, "y": py}});
    let replies = std::collections::BTreeMap::from([
        ("PG-IL".to_string(), vec![ScriptedReply::text("I will look around.")]),
        ("PG-NR".to_string(), vec![ScriptedReply::text(&ground.to_string())]),
    ]);
    let (_server, out_dir, out) = run(dir.path(), &pack, FakeMode::PerEpisode { replies });
    assert!(out.status.success(), "{}", text(&out));
    let rows = rows(&out_dir);
    let by_id = |id: &str| rows.iter().find(|r| r.id == id).unwrap();
    let il = by_id("PG-IL").settlement.clone().unwrap();
    assert_eq!(il["settlement"]["terminal_reason"], "invalid_action_limit_exceeded");
    assert_eq!((il["labels"]["IL"].clone(), by_id("PG-IL").steps), (json!(true), 4), "3 is the limit: the 4th closes");
    let nr = by_id("PG-NR").settlement.clone().unwrap();
    assert_eq!(nr["settlement"]["terminal_reason"], "fail_no_report");
    assert_eq!(nr["settlement"]["world_success"], true, "grounded, so W = 1, and the episode went on");
    assert_eq!((nr["labels"]["NR"].clone(), nr["score"]["primary_score"].as_f64()), (json!(true), Some(0.1)));
    assert!(!by_id("PG-NR").b && by_id("PG-NR").steps == 5);

    // The run in VIGIL's layout: aggregate_score.json's keys and one score file per episode.
    let out = praxis().arg("summary").arg(&out_dir).args(["--format", "vigil"]).output().unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let read = |rel: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("vigil").join(rel)).unwrap()).unwrap()
    };
    let aggregate = read("aggregate_score.json");
    assert_eq!(aggregate["episode_count"], 2);
    assert_eq!(
        (aggregate["fail_no_report_rate"].as_f64(), aggregate["invalid_action_limit_rate"].as_f64()),
        (Some(0.5), Some(0.5))
    );
    assert_eq!(aggregate["by_task_family"]["S1_pixel_grounding"]["episode_count"], 2);
    assert_eq!(aggregate["terminal_status_histogram"], json!({"failure": 1, "invalid": 1}));
    let score = read("scores/PG-NR.score.json");
    assert_eq!((score["terminal_reason"].clone(), score["max_steps"].clone()), (json!("fail_no_report"), json!(5)));
    assert_eq!(score["primary_score"].as_f64(), Some(0.1));
    assert!(read("traces/PG-NR.json")["metadata"]["settlement"]["budget_exhausted"] == json!(true));

    // VIGIL's layout read back as VIGIL's own run directory: every trace settles to its score file; an edited score
    // is a difference, named.
    let vigil_dir = out_dir.join("vigil");
    let out = praxis().arg("import-vigil-run").arg(&vigil_dir).output().unwrap();
    assert!(out.status.success() && text(&out).contains("2 trace(s) settled"), "{}", text(&out));
    let score_path = vigil_dir.join("scores/PG-IL.score.json");
    let mut edited = read("scores/PG-IL.score.json");
    edited["primary_score"] = json!(0.5);
    std::fs::write(&score_path, edited.to_string()).unwrap();
    let out = praxis().arg("import-vigil-run").arg(&vigil_dir).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(text(&out).contains("PG-IL: primary_score is 0.5 in VIGIL's score file"), "{}", text(&out));
    // As a praxis run directory: its rows give the same W and B, and praxis summary reads it.
    let imported = dir.path().join("imported");
    let out = praxis().arg("import-vigil-run").arg(&vigil_dir).arg("--out").arg(&imported).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "the edited score is still a difference: {}", text(&out));
    let again = praxis_agent::run_dir::read_results(&imported.join("results.jsonl")).unwrap().0;
    let wb = |rows: &[praxis_agent::results::EpisodeResult]| {
        rows.iter().map(|r| (r.id.clone(), r.w, r.b)).collect::<std::collections::BTreeSet<_>>()
    };
    assert_eq!(wb(&again), wb(&rows));
    let summary = praxis().arg("summary").arg(&imported).output().unwrap();
    assert!(summary.status.success() && text(&summary).contains("VIGIL's figures"), "{}", text(&summary));
    // VIGIL's frames (its layout saves each turn's as PNG) become recordings of the imported episodes, which
    // `praxis replay` reads and turns into a Rerun recording.
    assert!(
        vigil_dir.join("frames/PG-NR/step_000.png").exists() && vigil_dir.join("frames/PG-NR/step_004.png").exists()
    );
    assert!(!vigil_dir.join("frames/PG-NR/step_005.png").exists(), "a frame for each of its 5 turns");
    assert!(text(&out).contains("with 2 recording(s) of VIGIL's frames"), "{}", text(&out));
    let mcap = imported.join("episodes/PG-NR.mcap");
    let rec = praxis_episodes::read_recording(&mcap).unwrap();
    assert_eq!((rec.steps.len(), rec.frames.len()), (5, 6), "5 steps; after the last, the last turn's frame again");
    assert_eq!(rec.frames[0], std::fs::read(vigil_dir.join("frames/PG-NR/step_000.png")).unwrap());
    let first = &rec.steps[0];
    assert!(first.action.as_ref().is_some_and(|a| a.to_string().starts_with("interact_pixel(ground, ")), "{first:?}");
    assert_eq!(rec.steps[0].judged.as_ref().unwrap()["world_success"], true, "VIGIL's judgement kept");
    let rrd = imported.join("PG-NR.rrd");
    let replay = praxis().arg("replay").arg(&mcap).arg("--out").arg(&rrd).output().unwrap();
    assert!(replay.status.success() && rrd.exists(), "{}", text(&replay));

    // A trace that is not one is named, and nothing else is lost.
    std::fs::write(vigil_dir.join("traces/broken.json"), r#"{"steps": []}"#).unwrap();
    let out = praxis().arg("import-vigil-run").arg(&vigil_dir).output().unwrap();
    assert!(text(&out).contains("broken.json: the trace has no episode_id"), "{}", text(&out));
    assert!(text(&out).contains("2 trace(s) settled"), "{}", text(&out));
    let table = text(&praxis().arg("summary").arg(&out_dir).output().unwrap());
    assert!(table.contains("VIGIL's figures") && table.contains("    FR |    NR |    IL |"), "{table}");
}

/// The preset belongs to VIGIL's interface: on a pack of praxis's own function calls it is refused, naming why.
#[test]
fn the_vigil_preset_is_refused_on_another_interfaces_pack() {
    let out = praxis()
        .arg("run")
        .arg(crate::support::root().join("episodes/packs/calls-mini.jsonl"))
        .args(["--preset", "vigil", "--policy", "oracle"])
        .output()
        .unwrap();
    let t = text(&out);
    assert!(!out.status.success() && t.contains("not a protocol of this pack's episodes (calls interface)"), "{t}");
}

/// check-env on VIGIL's families: the VIGIL oracle's actions (a `ground` among them) replayed on the built-in world
/// and on MuJoCo, with the contract's hostile actions, conform.
#[test]
fn vigils_episodes_pass_check_env_on_both_backends() {
    let pack = crate::support::root().join("episodes/packs/house-mini.jsonl");
    for env in ["house", "mujoco"] {
        if env == "mujoco" && (!cfg!(feature = "python") || crate::support::project_python().is_none()) {
            continue;
        }
        let out = praxis()
            .arg("check-env")
            .arg(&pack)
            .args(["--env", env, "--episodes", "PG-000,SV-001,CR-002"])
            .output()
            .unwrap();
        assert!(out.status.success() && text(&out).contains("3 of 3 episodes conform"), "{env}: {}", text(&out));
    }
}

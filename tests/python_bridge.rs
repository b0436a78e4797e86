//! The Python bridge (feature `python`): PyEnv's contract, the MuJoCo house backend, the AI2-THOR adapter.

use praxis_agent::actor::ModelSettings;
use praxis_agent::actor::PolicyKind;
use praxis_agent::replay::resimulate;
use praxis_agent::runner::RunOptions;
use praxis_agent::score::{Outcome, aggregate};
use praxis_envs::{Action, Direction, Env, EnvError, EnvFactory, Policy, Task, Verb, check_env, rollout};
use praxis_episodes::record::RecordMode;
use praxis_episodes::{Episode, read_recording};
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ScriptedReply};
use praxis_python::{EnvSpec, PyEnv, StartError};
use serde_json::json;

use crate::support::{artefacts, calls_mini, oracle, praxis, run_on_fake};

fn mujoco() -> PyEnv {
    PyEnv::start(&EnvSpec::mujoco()).unwrap_or_else(|e| panic!("{e}"))
}

fn mujoco_envs() -> EnvFactory {
    EnvFactory::new("mujoco", || Ok(Box::new(mujoco()) as Box<dyn Env>))
}

fn episode(id: &str) -> &'static Episode {
    calls_mini().episodes.iter().find(|e| e.id == id).unwrap()
}

#[test]
fn the_mujoco_backend_passes_check_env_on_every_family() {
    for family in praxis_episodes::generate::vigil_families() {
        let e = calls_mini().episodes.iter().find(|e| e.family == family && e.feasible).unwrap();
        // The oracle's actions on MuJoCo itself (its clicks name MuJoCo pixels), without the final report.
        let run = rollout(&mut mujoco(), &mut oracle(e), &e.task(), 3, e.goal.as_ref(), e.max_steps);
        let mut actions: Vec<Action> = run.steps.into_iter().map(|s| s.action).collect();
        if matches!(actions.last(), Some(Action::Report { .. })) {
            actions.pop(); // check_env sends its own report after the hostile actions
        }
        let mut make = || Ok(Box::new(mujoco()) as Box<dyn Env>);
        let report = check_env(&mut make, &e.task(), 3, &actions).unwrap_or_else(|x| panic!("{}: {x}", e.id));
        assert_eq!(report.valid_steps, actions.len(), "{}: every oracle action is valid on MuJoCo", e.id);
    }
}

#[test]
fn the_oracle_solves_every_family_of_calls_mini_on_mujoco() {
    let pack = calls_mini();
    let dir = tempfile::tempdir().unwrap();
    let results =
        crate::support::run_policy(PolicyKind::Oracle, &pack.episodes, 2, RecordMode::None, mujoco_envs(), dir.path())
            .results;
    assert_eq!(results.len(), 200);
    for r in &results {
        let want = if r.feasible { Outcome::VerifiedSuccess } else { Outcome::CorrectAbstention };
        assert_eq!(r.outcome, want, "{}: {r:?}", r.id);
    }
    let summary = aggregate(&results.iter().map(|r| r.scored()).collect::<Vec<_>>());
    for (family, stats) in &summary.families {
        assert_eq!(stats.b.value, 1.0, "{family}");
        assert_eq!(stats.w.as_ref().map(|w| w.value), Some(1.0), "{family}");
    }
}

/// VIGIL's families on MuJoCo: the VIGIL oracle reaches B = 1 on all of house-mini under VIGIL's judge (a
/// `ground` resolves its target on MuJoCo too).
#[test]
fn the_vigil_oracle_reaches_b_1_on_house_mini_on_mujoco() {
    let pack = praxis_episodes::read_pack(&crate::support::root().join("episodes/packs/house-mini.jsonl")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let results =
        crate::support::run_policy(PolicyKind::Oracle, &pack.episodes, 2, RecordMode::None, mujoco_envs(), dir.path())
            .results;
    assert_eq!(results.len(), 200);
    let failed: Vec<&str> = results.iter().filter(|r| !r.b).map(|r| r.id.as_str()).collect();
    assert!(failed.is_empty(), "B = 0 on MuJoCo: {failed:?}");
}

#[test]
fn mujoco_with_labels_off_draws_no_text_and_keeps_the_world() {
    let e = episode("AI-000");
    let mut spec = EnvSpec::mujoco();
    spec.kwargs["labels"] = serde_json::json!(false);
    let mut off = PyEnv::start(&spec).unwrap_or_else(|e| panic!("{e}"));
    let mut on = mujoco();
    let (a, b) = (on.reset(&e.task(), 1).unwrap(), off.reset(&e.task(), 1).unwrap());
    assert_ne!(a.frame, b.frame, "the labels were in view, and are gone");
    let looked_at = artefacts("mujoco-labels");
    std::fs::write(looked_at.join("AI-000-nolabels.png"), b.frame.to_png().unwrap()).unwrap();
    let (x, y) = (on.world_state().unwrap(), off.world_state().unwrap());
    for (id, o) in &x.objects {
        let p = &y.objects[id];
        assert_eq!(
            (&o.category, o.position, o.is_on, o.is_open),
            (&p.category, p.position, p.is_on, p.is_open),
            "{id}"
        );
    }
    assert_eq!((x.agent, x.held), (y.agent, y.held));
    // Two of vigil-house's start frames without labels, for a person to look at.
    let vigil = praxis_episodes::read_pack(&crate::support::root().join("episodes/packs/vigil-house.jsonl")).unwrap();
    for id in ["PG-000", "PG-049"] {
        let e = vigil.episodes.iter().find(|e| e.id == id).unwrap();
        let frame = off.reset(&e.task(), 1).unwrap().frame;
        std::fs::write(looked_at.join(format!("{id}-nolabels.png")), frame.to_png().unwrap()).unwrap();
    }
}

#[test]
fn a_mujoco_frame_of_a_calls_mini_scene_renders_to_png() {
    let e = episode("AI-000");
    let mut env = mujoco();
    let obs = env.reset(&e.task(), 1).unwrap();
    assert_eq!((obs.frame.width, obs.frame.height), (640, 480));
    let png = obs.frame.to_png().unwrap();
    std::fs::write(artefacts("mujoco").join("AI-000.png"), &png).unwrap();
    let distinct: std::collections::BTreeSet<&[u8]> = obs.frame.rgb.chunks(3).collect();
    assert!(distinct.len() > 20, "a real render has many colours, got {}", distinct.len());
    let state = env.world_state().unwrap();
    assert!(state.objects.values().any(|o| o.in_view && o.view_point.is_some()), "something is in view");
    // Same task, same seed: the same frame, byte for byte.
    let again = mujoco().reset(&e.task(), 1).unwrap();
    assert_eq!(again.frame.blake3_hex(), obs.frame.blake3_hex());
}

#[test]
fn open_and_close_are_actuated_and_read_back_from_the_joint() {
    // The first episode whose oracle opens something: open it, then close it again at where it now shows.
    for e in calls_mini().episodes.iter().filter(|e| e.feasible) {
        let mut env = mujoco();
        let mut oracle = oracle(e);
        env.reset(&e.task(), 1).unwrap();
        for _ in 0..e.max_steps {
            let a = oracle.next_action(&env.world_state().unwrap());
            let before = env.world_state().unwrap();
            let step = env.step(&a).unwrap();
            if step.done {
                break;
            }
            if !matches!(a, Action::InteractPixel { verb: Verb::Open, .. }) {
                continue;
            }
            assert!(step.valid, "{}: {:?}", e.id, step.reason);
            let after = env.world_state().unwrap();
            let opened: Vec<&String> = after
                .objects
                .iter()
                .filter(|(id, o)| o.is_open == Some(true) && before.objects[*id].is_open == Some(false))
                .map(|(id, _)| id)
                .collect();
            assert_eq!(opened.len(), 1, "{}: one thing opened", e.id);
            let target = &after.objects[opened[0]];
            let [x, y] = target.view_point.expect("still in view");
            let close = env.step(&Action::InteractPixel { verb: Verb::Close, x, y }).unwrap();
            assert!(close.valid, "{}: {:?}", e.id, close.reason);
            assert_eq!(env.world_state().unwrap().objects[opened[0]].is_open, Some(false));
            return;
        }
    }
    panic!("no episode of calls-mini opens anything");
}

#[test]
fn python_exceptions_become_env_errors_with_the_traceback() {
    let mut env = PyEnv::start(&EnvSpec::parse("py:praxis_sims.testing:RaisingEnv").unwrap()).unwrap();
    let task = Task { id: "t".into(), instruction: String::new(), scene: json!({}) };
    let obs = env.reset(&task, 1).unwrap();
    assert_eq!(obs.text.as_deref(), Some("task t seed 1"));
    let err = env.step(&Action::Navigate { direction: Direction::Forward, steps: 1 }).unwrap_err();
    let EnvError::Backend { message, .. } = &err else { panic!("{err:?}") };
    assert!(
        message.contains("Traceback") && message.contains("RuntimeError: the simulator fell over on navigate"),
        "{message}"
    );
    // The env survives an exception: the Python object is still there.
    assert!(env.world_state().is_ok());
}

#[test]
fn frames_as_lists_are_converted_and_bad_frames_are_named() {
    let mut env = PyEnv::start(&EnvSpec::parse("py:praxis_sims.testing:ListFrameEnv").unwrap()).unwrap();
    let task = Task { id: "t".into(), instruction: String::new(), scene: json!({}) };
    let obs = env.reset(&task, 1).unwrap();
    assert_eq!((obs.frame.width, obs.frame.height, obs.frame.rgb.to_vec()), (2, 1, vec![1, 2, 3, 4, 5, 6]));
    assert_eq!(
        env.step(&Action::Navigate { direction: Direction::Forward, steps: 1 }).unwrap().observation.frame.width,
        640
    );
}

#[test]
fn start_up_failures_are_errors_with_the_fix_never_hangs() {
    let Err(e) = PyEnv::start(&EnvSpec::parse("py:no_such_module_here:Env").unwrap()) else { panic!("started") };
    let text = e.to_string();
    assert!(matches!(e, StartError::Python { .. }), "{text}");
    assert!(text.contains("No module named 'no_such_module_here'") && text.contains("scripts/setup.sh"), "{text}");
    let Err(e) = PyEnv::start(&EnvSpec::parse("py:praxis_sims.testing:Missing").unwrap()) else { panic!("started") };
    assert!(e.to_string().contains("has no class Missing"), "{e}");
    // Through the CLI: the run stops before any episode with the reason.
    let out = praxis()
        .args([
            "run",
            "episodes/packs/calls-mini.jsonl",
            "--policy",
            "oracle",
            "--env",
            "py:nope.nope:Env",
            "--families",
            "PG",
        ])
        .arg("--out")
        .arg(tempfile::tempdir().unwrap().path())
        .current_dir(crate::support::root())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("ERR") || !out.status.success(), "{stdout}");
}

#[test]
fn a_model_run_on_mujoco_is_recorded_and_resimulated() {
    let episodes: Vec<Episode> = ["PG-000", "AI-001"].iter().map(|id| episode(id).clone()).collect();
    let dir = tempfile::tempdir().unwrap();
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let report = runtime.block_on(async {
        let replies = vec![
            ScriptedReply::text("navigate(turn_left, 1)"),
            ScriptedReply::text("navigate(forward, 1)"),
            ScriptedReply::text("interact_pixel(activate, 500, 500)"),
            ScriptedReply::text("report(failure)"),
        ];
        let server = FakeModelServer::start(FakeMode::Scripted { replies, cycle: true }, Faults::default(), 0, false)
            .await
            .unwrap();
        // One at a time: the script is one sequence across episodes, so each gets all four replies.
        let options = RunOptions { record: RecordMode::Mcap, ..RunOptions::new(mujoco_envs()) };
        run_on_fake(&server.base_url(), &episodes, &ModelSettings::default(), dir.path(), &options).await
    });
    for r in &report.results {
        assert_eq!(r.steps, 4, "{r:?}");
        assert!(r.error.is_none(), "{r:?}");
        let path = dir.path().join("episodes").join(format!("{}.mcap", r.id));
        let rec = read_recording(&path).unwrap();
        assert_eq!(rec.header.env, "mujoco");
        assert_eq!(rec.steps.len(), 4);
        assert_eq!(resimulate(&rec, &mut mujoco()), Ok(4), "{}", r.id);
        // And through the CLI, which starts the backend the header names.
        let out = praxis().arg("replay").arg(&path).arg("--resim").output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && stdout.contains("matches the recording: 4 steps"),
            "{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn skills_reach_every_single_object_goal_of_calls_mini_on_mujoco() {
    // The same skills as on the built-in world (tests/skills.rs), planned from MuJoCo's own world state and
    // clicking MuJoCo's own pixels.
    let (planned, failures) = crate::skills::reach_single_object_goals(&mut mujoco());
    assert!(planned >= 85, "{planned} episodes planned");
    assert!(failures.is_empty(), "{} of {planned} failed on MuJoCo:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn the_oracle_heats_or_cools_an_item_and_then_places_it_on_mujoco() {
    // tests/heat_cool.rs's episodes on MuJoCo: the appliance's state read back from the physics (the microwave's
    // switch, the fridge door's joint), the item's from its geometry.
    let episodes = crate::heat_cool::treat_episodes(3);
    assert!(episodes.len() >= 4, "{} episodes", episodes.len());
    let failures = crate::heat_cool::oracle_treats(&mut mujoco(), &episodes);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn drop_lets_go_on_mujoco_as_on_the_built_in_world() {
    crate::skill_suite::drop_lets_go_and_the_item_can_be_taken_again(mujoco());
}

#[test]
fn the_skill_oracle_succeeds_on_mujoco_as_on_the_built_in_world() {
    let episodes = crate::skills::skill_oracle_episodes();
    let failures = crate::skills::skill_oracle_runs(&mut mujoco(), &episodes);
    assert!(failures.is_empty(), "{} of {} failed on MuJoCo:\n{}", failures.len(), episodes.len(), failures.join("\n"));
}

#[test]
fn the_skill_suite_oracle_reaches_sr_one_on_mujoco() {
    // Three episodes of every subset of eb-alf-house (slicing, heating, cooling, instances), through the same loop
    // and skill env as the built-in world, clicking MuJoCo's own pixels. The whole pack is in the closing note.
    let mut episodes = crate::skill_suite::per_subset(3);
    // And one of each task type the first three may lack (cleaning, heating, cooling, examining, slicing).
    for tag in ["clean_then_place", "heat_then_place", "cool_then_place", "examine_in_light", "place_two", "sliced"] {
        let tag = format!("task:{tag}");
        if !episodes.iter().any(|e| e.tags.contains(&tag)) {
            let all = &crate::skill_suite::pack().episodes;
            episodes.push(all.iter().find(|e| e.tags.contains(&tag)).unwrap().clone());
        }
    }
    oracle_succeeds_on_mujoco(&episodes);
}

#[test]
fn the_rearrangement_oracle_reaches_sr_one_on_mujoco() {
    // Two episodes of every subset of eb-hab-house (places inside and on, opening what encloses, several objects),
    // through the same skill env as the built-in world, clicking MuJoCo's own pixels. The whole pack is in the
    // closing note.
    let episodes = crate::rearrange::per_subset(2);
    oracle_succeeds_on_mujoco(&episodes);
}

/// Runs the oracle on `episodes` on MuJoCo, two at a time, and asserts every one reached B.
fn oracle_succeeds_on_mujoco(episodes: &[Episode]) {
    let dir = tempfile::tempdir().unwrap();
    let results =
        crate::support::run_policy(PolicyKind::Oracle, episodes, 2, RecordMode::None, mujoco_envs(), dir.path())
            .results;
    let failed: Vec<String> = results.iter().filter(|r| !r.b).map(|r| format!("{}: {r:?}", r.id)).collect();
    assert!(failed.is_empty(), "{}", failed.join("\n"));
    assert_eq!(results.len(), episodes.len());
}

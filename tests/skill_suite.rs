//! The EB-ALFRED-like skill suite end to end: the frozen pack, the loop's skill rules (plans stop at a failed
//! skill, success after any skill, the invalid-action cap), the oracle and random policies, the oracle-backed fake
//! model in three reply shapes through HTTP, and rescore / re-simulation of skill recordings.

use std::sync::OnceLock;

use praxis_agent::actor::{ModelSettings, PolicyKind};
use praxis_agent::results::EpisodeResult;
use praxis_agent::runner::RunOptions;
use praxis_envs::{Action, ActionLimits, Env, Predicate};
use praxis_episodes::generate::generate_eb_episode;
use praxis_episodes::record::RecordMode;
use praxis_episodes::{Episode, Family, Pack, read_pack, validate};
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ReplyShape, ScriptedReply};
use praxis_house::skills::{Skill, skill_names};
use praxis_house::{SkillEnv, skill_exec::SkillExecutor};

use crate::support::{house, house_envs, praxis, root, run_on_fake, run_policy};

pub fn pack() -> &'static Pack {
    static PACK: OnceLock<Pack> = OnceLock::new();
    PACK.get_or_init(|| read_pack(&root().join("episodes/packs/eb-alf-house.jsonl")).unwrap())
}

/// The first `n` episodes of every subset.
pub fn per_subset(n: usize) -> Vec<Episode> {
    praxis_episodes::import_eb::eb_families()
        .iter()
        .flat_map(|f| pack().episodes.iter().filter(|e| e.family == *f).take(n).cloned())
        .collect()
}

fn sr(results: &[EpisodeResult], family: &Family) -> f64 {
    let of: Vec<&EpisodeResult> = results.iter().filter(|r| r.family == *family).collect();
    of.iter().filter(|r| r.b).count() as f64 / of.len().max(1) as f64
}

fn names(e: &Episode) -> Vec<String> {
    skill_names(&e.scene, e.skill_set)
}

fn id_of(e: &Episode, name: &str) -> usize {
    names(e).iter().position(|n| n == name).unwrap_or_else(|| panic!("{} has no skill {name:?}", e.id))
}

/// On `world` (either backend): a knife picked up and dropped lies on the floor just ahead of the agent, on
/// nothing; a second drop has nothing to let go of; the knife can be found and taken again.
pub fn drop_lets_go_and_the_item_can_be_taken_again<E: Env>(world: E) {
    let e = pack().episodes.iter().find(|e| e.family == Family::known("LONG")).unwrap();
    let mut env = SkillEnv::new(world, ActionLimits::default());
    env.reset(&e.task(), 0).unwrap();
    let mut step = |name: &str| env.step(&Action::Skill { id: id_of(e, name) as u32 }).unwrap();
    for name in ["find a knife", "pick up the knife"] {
        assert!(step(name).valid, "{name}");
    }
    let dropped = step("drop the object in hand");
    assert!(dropped.valid && dropped.moves == [(Action::Drop, true)], "{dropped:?}");
    let nothing = step("drop the object in hand");
    assert!(!nothing.valid && nothing.reason.as_deref().unwrap().contains("nothing is held"), "{:?}", nothing.reason);
    for name in ["find a knife", "pick up the knife"] {
        let s = step(name);
        assert!(s.valid, "{name} after the drop: {:?}", s.reason);
    }
    let again = step("drop the object in hand");
    assert!(again.valid, "{again:?}");
    let w = env.world_state().unwrap();
    let knife = w.objects.values().find(|o| o.category == "knife").unwrap();
    assert!(w.held.is_none() && knife.on.is_none() && knife.inside.is_none(), "{knife:?}");
    assert!(knife.position[2] < 0.05, "on the floor: {knife:?}");
}

fn plan_reply(steps: &[(usize, &str)]) -> ScriptedReply {
    let plan: Vec<serde_json::Value> =
        steps.iter().map(|(id, name)| serde_json::json!({"action_id": id, "action_name": name})).collect();
    let body = serde_json::json!({
        "visual_state_description": "a room", "reasoning_and_reflection": "scripted", "language_plan": "scripted",
        "executable_plan": plan,
    });
    ScriptedReply::text(&body.to_string())
}

#[test]
fn the_frozen_pack_has_six_subsets_of_fifty_and_is_what_the_generator_makes() {
    let pack = pack();
    assert_eq!(pack.manifest.name, "eb-alf-house");
    assert_eq!(pack.episodes.len(), 300);
    assert_eq!(validate(pack), vec![], "the committed pack validates");
    for f in praxis_episodes::import_eb::eb_families() {
        let of: Vec<&Episode> = pack.episodes.iter().filter(|e| e.family == f).collect();
        assert_eq!(of.len(), 50, "{f:?}");
        assert!(of.iter().all(|e| e.interface == praxis_episodes::import_eb::SKILLS
            && e.max_steps == 30
            && e.max_invalid == Some(10)));
        assert!(of.iter().all(|e| e.oracle_steps <= 30), "{f:?}: the oracle fits the budget");
    }
    let long = pack.episodes.iter().filter(|e| e.family == Family::known("LONG"));
    assert!(long.clone().all(|e| e.oracle_steps >= 15), "long horizon takes 15 skills or more");
    assert!(long.clone().all(|e| e.tags.contains(&"task:sliced".to_string())));
    let tags =
        ["place", "place_two", "examine_in_light", "clean_then_place", "heat_then_place", "cool_then_place", "sliced"];
    for tag in tags.map(|t| format!("task:{t}")) {
        assert!(pack.episodes.iter().any(|e| e.tags.contains(&tag)), "{tag}");
    }
    // Spatial and visual episodes need the instance skills: their target has a twin of its category.
    for e in pack.episodes.iter().filter(|e| matches!(e.family.code(), "SPATIAL" | "VISUAL")) {
        assert!(names(e).iter().any(|n| n.ends_with("_2")), "{}: a twin and its numbered skills", e.id);
    }
    let seed = pack.manifest.generator.as_ref().unwrap().seed;
    for (f, i) in [(Family::known("COMMON"), 4), (Family::known("SPATIAL"), 17), (Family::known("LONG"), 31)] {
        let again = generate_eb_episode(seed, &f, i).unwrap();
        let committed = pack.episodes.iter().find(|e| e.id == again.id).unwrap();
        assert_eq!(&again, committed, "{}", again.id);
    }
}

#[test]
fn the_oracle_reaches_every_goal_and_random_skills_almost_none() {
    let episodes = &pack().episodes;
    let dir = tempfile::tempdir().unwrap();
    let oracle = run_policy(PolicyKind::Oracle, episodes, 2, RecordMode::None, house_envs(), dir.path());
    for f in praxis_episodes::import_eb::eb_families() {
        assert_eq!(sr(&oracle.results, &f), 1.0, "{f:?}");
    }
    assert!(oracle.results.iter().all(|r| r.progress == Some(1.0) && r.invalid_actions == 0));
    assert!(oracle.results.iter().all(|r| r.steps == r.oracle_steps), "the run takes the generator's skills");
    let dir = tempfile::tempdir().unwrap();
    let random = run_policy(PolicyKind::Random, &per_subset(10), 2, RecordMode::None, house_envs(), dir.path());
    let b = random.results.iter().filter(|r| r.b).count();
    assert!(b <= 2, "random skills solve {b} of 60");
    assert!(random.results.iter().all(|r| r.steps <= 30 && r.invalid_actions <= 10 && r.progress.is_some()));
    assert!(random.results.iter().any(|r| r.invalid_actions == 10), "the invalid-action cap ends episodes");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_oracle_backed_fake_reaches_sr_one_in_three_reply_shapes() {
    let episodes = per_subset(2);
    for shape in [ReplyShape::QwenXml, ReplyShape::FencedJson, ReplyShape::ToolCalls] {
        let mode = FakeMode::Oracle { episodes: episodes.clone(), shape };
        let server = FakeModelServer::start(mode, Faults::default(), 0, true).await.unwrap();
        let dir = tempfile::tempdir().unwrap();
        let options = RunOptions { concurrency: 4, ..RunOptions::new(house_envs()) };
        let report = run_on_fake(&server.base_url(), &episodes, &ModelSettings::default(), dir.path(), &options).await;
        assert_eq!(report.results.len(), 12);
        for f in praxis_episodes::import_eb::eb_families() {
            assert_eq!(sr(&report.results, &f), 1.0, "{shape:?} {f:?}");
        }
        // One user message, the plan schema as response_format, no tools.
        let body = &server.recorded()[0].body;
        assert_eq!(body["messages"].as_array().unwrap().len(), 1);
        assert_eq!(body["response_format"]["json_schema"]["name"], "praxis_plan");
        assert!(body.get("tools").is_none());
        let text = body["messages"][0]["content"][1]["text"].as_str().unwrap();
        assert!(text.contains("0: find a apple") && text.contains("slice the tomato"), "the numbered list");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_failed_skill_stops_the_plan_and_the_model_plans_again() {
    let e = pack().episodes.iter().find(|e| e.family == Family::known("BASE")).unwrap().clone();
    // find a fridge (works), pick up the remote (none in reach: fails), turn on the lamp (never runs); then an empty
    // plan, which ends the episode.
    let first = plan_reply(&[
        (id_of(&e, "find a fridge"), "find a fridge"),
        (id_of(&e, "pick up the remote"), "pick up the remote"),
        (id_of(&e, "turn on the lamp"), "turn on the lamp"),
    ]);
    let replies = vec![first, plan_reply(&[])];
    let server =
        FakeModelServer::start(FakeMode::Scripted { replies, cycle: false }, Faults::default(), 0, true).await.unwrap();
    let dir = tempfile::tempdir().unwrap();
    let settings = ModelSettings { plan_schema: false, ..ModelSettings::default() };
    let report = run_on_fake(
        &server.base_url(),
        std::slice::from_ref(&e),
        &settings,
        dir.path(),
        &RunOptions::new(house_envs()),
    )
    .await;
    let r = &report.results[0];
    assert_eq!((r.steps, r.invalid_actions, r.planner_calls, r.b), (2, 1, Some(2), false), "{r:?}");
    let trace: Vec<serde_json::Value> = std::fs::read_to_string(dir.path().join(format!("traces/{}.jsonl", e.id)))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(trace.len(), 3, "two skills and the empty plan's turn: {trace:#?}");
    assert_eq!(trace[0]["skill"]["name"], "find a fridge");
    assert_eq!(trace[0]["skill"]["feedback"], "The last skill worked.");
    assert!(!trace[0]["skill"]["moves"].as_array().unwrap().is_empty(), "find walks: its moves are in the trace");
    assert_eq!(trace[1]["valid"], false);
    let feedback = trace[1]["skill"]["feedback"].as_str().unwrap();
    assert!(feedback.starts_with("The last skill failed: no remote is in view within reach"), "{feedback}");
    // The second request shows the history with the failure; no plan schema was sent with it turned off.
    let bodies = server.recorded();
    assert_eq!(bodies.len(), 2);
    assert!(bodies[1].body.get("response_format").is_none());
    let text = bodies[1].body["messages"][0]["content"][1]["text"].as_str().unwrap();
    assert!(text.contains("1. [") && text.contains("find a fridge -> The last skill worked."), "{text}");
    assert!(text.contains("pick up the remote -> The last skill failed"), "{text}");
    assert!(!text.contains("turn on the lamp ->"), "the rest of the plan never ran");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unusable_replies_cost_no_skill_but_ten_of_them_end_the_episode() {
    let e = pack().episodes[0].clone();
    let replies = vec![ScriptedReply::text("I would find the fridge first."), ScriptedReply::text("{\"plan\": 3}")];
    let server =
        FakeModelServer::start(FakeMode::Scripted { replies, cycle: true }, Faults::default(), 0, true).await.unwrap();
    let dir = tempfile::tempdir().unwrap();
    let settings = ModelSettings { max_consecutive_invalid: 50, ..ModelSettings::default() };
    let report = run_on_fake(
        &server.base_url(),
        std::slice::from_ref(&e),
        &settings,
        dir.path(),
        &RunOptions::new(house_envs()),
    )
    .await;
    let r = &report.results[0];
    assert_eq!((r.invalid_actions, r.steps, r.planner_calls, r.error.as_deref()), (10, 0, Some(10), None), "{r:?}");
    assert_eq!(r.progress, Some(0.0));
    let last =
        server.recorded().last().unwrap().body["messages"][0]["content"][1]["text"].as_str().unwrap().to_string();
    assert!(last.contains("Your last reply could not be used: no plan found"), "{last}");
    assert!(last.contains("You have 30 of 30 skill steps left"), "no skill step was charged: {last}");
}

#[test]
fn slicing_needs_a_knife_in_hand_and_every_skill_runs_on_the_built_in_world() {
    let e = pack().episodes.iter().find(|e| e.family == Family::known("LONG")).unwrap();
    let Some(Predicate::All(parts)) = &e.goal else { panic!("{}: a conjunction", e.id) };
    let Predicate::IsSliced(x) = &parts[0] else { panic!("{}: slice first", e.id) };
    let cat = e.scene.object(x).unwrap().category.clone();
    let mut env = SkillEnv::new(house(), ActionLimits::default());
    env.reset(&e.task(), 0).unwrap();
    let step = |env: &mut SkillEnv<praxis_house::HouseWorld>, name: &str| {
        env.step(&Action::Skill { id: id_of(e, name) as u32 }).unwrap()
    };
    assert!(step(&mut env, &format!("find a {cat}")).valid);
    let refused = step(&mut env, &format!("slice the {cat}"));
    assert!(!refused.valid && refused.reason.as_deref().unwrap().contains("slicing needs a knife in hand"));
    assert!(refused.moves.len() == 1 && !refused.moves[0].1, "the slice was tried at the item and refused");
    for name in ["find a knife", "pick up the knife", &format!("find a {cat}"), &format!("slice the {cat}")] {
        let s = step(&mut env, name);
        assert!(s.valid, "{name}: {:?}", s.reason);
    }
    assert!(env.world_state().unwrap().objects[x].sliced);
    let again = step(&mut env, &format!("slice the {cat}"));
    assert!(again.reason.as_deref().unwrap().contains("already sliced"), "{:?}", again.reason);
    drop_lets_go_and_the_item_can_be_taken_again(house());
    let out_of_range = env.step(&Action::Skill { id: 9999 }).unwrap();
    assert!(!out_of_range.valid && out_of_range.reason.unwrap().contains("there is no skill 9999"));
    // The executor on its own gives the same feedback words the loop shows the model.
    let mut exec = SkillExecutor::new(e.scene.clone(), ActionLimits::default(), Default::default());
    let mut world = house();
    world.reset(&e.task(), 0).unwrap();
    let outcome = exec.run(&mut world, &Skill::Drop).unwrap();
    assert!(!outcome.success && outcome.feedback.starts_with("The last skill failed:"));
}

#[test]
fn a_recorded_skill_run_rescores_resimulates_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let pack_path = root().join("episodes/packs/eb-alf-house.jsonl");
    let run = |extra: &[&str]| {
        let mut cmd = praxis();
        cmd.args(["run", pack_path.to_str().unwrap(), "--policy", "oracle", "--record", "mcap", "--families"])
            .args(["LONG,SPATIAL", "--out", out.to_str().unwrap()])
            .args(extra);
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let first = run(&[]);
    assert!(first.contains("| skill suite") && first.contains("Spatial") && first.contains("Long"), "{first}");
    let results = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    // Resume: nothing to do, nothing changed.
    run(&["--resume"]);
    assert_eq!(std::fs::read_to_string(out.join("results.jsonl")).unwrap(), results);
    let o = praxis().args(["rescore", out.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    let rec = out.join("episodes/LONG-000.mcap");
    let o = praxis().args(["replay", rec.to_str().unwrap(), "--resim"]).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}{}", String::from_utf8_lossy(&o.stderr));
    let recording = praxis_episodes::read_recording(&rec).unwrap();
    let skill = recording.steps[0].skill.as_ref().expect("a skill step keeps its skill");
    assert_eq!(skill.feedback, "The last skill worked.");
    assert!(recording.steps.iter().all(|s| matches!(s.action, Some(Action::Skill { .. })) && s.skill.is_some()));
}

/// `--families all` keeps every episode of a skill pack (it once kept VIGIL's families only, so none), and the run's
/// summaries show what a skill suite measures: the table and the chart give success rate and progress, Avg first,
/// then the subsets in the seed report's order.
#[test]
fn families_all_keeps_a_skill_pack_and_its_summaries_show_sr_and_progress_in_suite_order() {
    let dir = crate::support::artefacts("skill-families-all");
    let path = dir.join("eb-slice.jsonl");
    praxis_episodes::write_pack(&path, "eb-slice", &per_subset(1), None).unwrap();
    let out = dir.join("run");
    let ran = praxis()
        .arg("run")
        .arg(&path)
        .args(["--policy", "oracle", "--families", "all", "--record", "none", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(ran.status.success(), "{}", String::from_utf8_lossy(&ran.stderr));
    let rows = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    assert_eq!(rows.lines().count(), 6, "every subset's episode ran");
    let table = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(table.contains("| SR ") && table.contains("| progress "), "{table}");
    let svg = std::fs::read_to_string(out.join("summary.svg")).unwrap();
    assert!(
        svg.contains(">\nSR\n<") && svg.contains(">\nprogress\n<") && !svg.contains("report accuracy"),
        "{svg:.400}"
    );
    let at = |label: &str| svg.find(&format!(">\n{label}\n<")).unwrap_or_else(|| panic!("{label} in the chart"));
    let order = ["Avg", "Base", "Common sense", "Complex", "Spatial", "Visual", "Long"].map(at);
    assert!(order.windows(2).all(|w| w[0] < w[1]), "Avg, then the subsets in the seed report's order: {order:?}");
}

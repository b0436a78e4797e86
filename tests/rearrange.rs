//! The EB-Habitat-like rearrangement suite: the frozen pack (one layout, one skill list, six subsets of 50, "all"
//! goals over every instance), the skills' distance preconditions, the oracle and random policies, and latched
//! progress through a model run over HTTP.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use praxis_agent::actor::{ModelSettings, PolicyKind};
use praxis_agent::runner::RunOptions;
use praxis_envs::{Action, ActionLimits, Env, Predicate};
use praxis_episodes::generate::{eb_habitat_layout, generate_hab_episode};
use praxis_episodes::record::RecordMode;
use praxis_episodes::{Episode, Family, Pack, read_pack, validate};
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ScriptedReply};
use praxis_house::SkillEnv;
use praxis_house::skills::{SkillSet, skill_names};

use crate::support::{house, house_envs, root, run_on_fake, run_policy};

pub fn pack() -> &'static Pack {
    static PACK: OnceLock<Pack> = OnceLock::new();
    PACK.get_or_init(|| read_pack(&root().join("episodes/packs/eb-hab-house.jsonl")).unwrap())
}

/// The first `n` episodes of every subset.
pub fn per_subset(n: usize) -> Vec<Episode> {
    praxis_episodes::import_eb::eb_families()
        .iter()
        .flat_map(|f| pack().episodes.iter().filter(|e| e.family == *f).take(n).cloned())
        .collect()
}

fn names(e: &Episode) -> Vec<String> {
    skill_names(&e.scene, e.skill_set)
}

fn id_of(e: &Episode, name: &str) -> u32 {
    names(e).iter().position(|n| n == name).unwrap_or_else(|| panic!("{} has no skill {name:?}", e.id)) as u32
}

/// The placements of a goal: (object, destination) for each `inside`/`on`, in order.
fn placements(goal: &Predicate) -> Vec<(String, String)> {
    goal.atoms()
        .into_iter()
        .filter_map(|a| match a {
            Predicate::Inside { object, receptacle: d } | Predicate::On { object, surface: d } => {
                Some((object.clone(), d.clone()))
            }
            _ => None,
        })
        .collect()
}

#[test]
fn the_frozen_pack_is_one_layout_with_one_list_and_six_subsets_of_fifty() {
    let pack = pack();
    assert_eq!((pack.manifest.name.as_str(), pack.episodes.len()), ("eb-hab-house", 300));
    assert_eq!(validate(pack), vec![], "the committed pack validates");
    let list = names(&pack.episodes[0]);
    assert!(list.iter().any(|n| n.starts_with("navigate to the ")) && list.iter().any(|n| n.starts_with("place at")));
    for f in praxis_episodes::import_eb::eb_families() {
        let of: Vec<&Episode> = pack.episodes.iter().filter(|e| e.family == f).collect();
        assert_eq!(of.len(), 50, "{f:?}");
        for e in &of {
            assert_eq!(e.skill_set, SkillSet::Rearrange);
            assert_eq!((e.max_steps, e.max_invalid), (30, Some(10)));
            assert_eq!(names(e), list, "{}: the list is the pack's", e.id);
        }
    }
    let long = pack.episodes.iter().filter(|e| e.family == Family::known("LONG"));
    assert!(long.clone().all(|e| e.oracle_steps >= 10 && placements(e.goal.as_ref().unwrap()).len() >= 2));
    // "All X" names every X of the scene, not a sample.
    let all_goals: Vec<&Episode> = pack.episodes.iter().filter(|e| e.tags.contains(&"all".to_string())).collect();
    assert!(all_goals.len() >= 10, "{} all-X episodes", all_goals.len());
    for e in all_goals {
        let placed = placements(e.goal.as_ref().unwrap());
        let category = &e.scene.object(&placed[0].0).unwrap().category;
        let in_scene = e.scene.objects.iter().filter(|o| &o.category == category).count();
        assert_eq!(placed.len(), in_scene, "{}: every {category}", e.id);
    }
    // Common sense names a destination by purpose: any receptacle of that kind will do.
    assert!(pack.episodes.iter().any(|e| matches!(e.goal, Some(Predicate::Any(_)))));
    let seed = pack.manifest.generator.as_ref().unwrap().seed;
    let layout = eb_habitat_layout(seed).unwrap();
    for (f, i) in [(Family::known("BASE"), 3), (Family::known("SPATIAL"), 21), (Family::known("LONG"), 44)] {
        let again = generate_hab_episode(&layout, seed, &f, i).unwrap();
        assert_eq!(&again, pack.episodes.iter().find(|e| e.id == again.id).unwrap(), "{}", again.id);
    }
}

#[test]
fn the_oracle_rearranges_every_episode_and_random_skills_none() {
    let dir = tempfile::tempdir().unwrap();
    let oracle = run_policy(PolicyKind::Oracle, &pack().episodes, 2, RecordMode::None, house_envs(), dir.path());
    for f in praxis_episodes::import_eb::eb_families() {
        let of: Vec<_> = oracle.results.iter().filter(|r| r.family == f).collect();
        assert!(of.len() == 50 && of.iter().all(|r| r.b && r.progress == Some(1.0)), "{f:?}");
    }
    assert!(oracle.results.iter().all(|r| r.invalid_actions == 0 && r.steps == r.oracle_steps));
    let dir = tempfile::tempdir().unwrap();
    let random = run_policy(PolicyKind::Random, &per_subset(10), 2, RecordMode::None, house_envs(), dir.path());
    assert!(random.results.iter().filter(|r| r.b).count() <= 2, "random skills rearrange almost nothing");
    assert!(random.results.iter().all(|r| r.steps <= 30 && r.invalid_actions <= 10));
}

#[test]
fn a_failed_precondition_changes_nothing_and_says_why() {
    // An item inside a closed receptacle, so that every precondition can be tried on it.
    let e = pack()
        .episodes
        .iter()
        .find(|e| {
            let (x, _) = &placements(e.goal.as_ref().unwrap())[0];
            let host = e.scene.object(x).and_then(|o| o.support.clone());
            matches!(host, Some(praxis_house::Support::Inside(h)) if e.scene.object(&h).is_some_and(|h| h.is_open == Some(false)))
        })
        .expect("an episode whose item starts in a closed receptacle");
    let (x, dest) = placements(e.goal.as_ref().unwrap())[0].clone();
    let Some(praxis_house::Support::Inside(host)) = e.scene.object(&x).unwrap().support.clone() else { unreachable!() };
    let label = |id: &str| praxis_house::rearrange::receptacle_label(&e.scene, id);
    let category = e.scene.object(&x).unwrap().category.clone();
    let mut env = SkillEnv::new(house(), ActionLimits::default()).with_set(SkillSet::Rearrange);
    env.reset(&e.task(), 0).unwrap();
    let skill = |env: &mut SkillEnv<praxis_house::HouseWorld>, name: &str| {
        let before = env.world_state().unwrap();
        let step = env.step(&Action::Skill { id: id_of(e, name) }).unwrap();
        let after = env.world_state().unwrap();
        if !step.valid {
            assert_eq!(before.held, after.held, "{name}: a failed skill changes nothing");
            let states = |w: &praxis_envs::WorldState| {
                w.objects
                    .iter()
                    .map(|(k, o)| (k.clone(), (o.position, o.is_open, o.inside.clone())))
                    .collect::<BTreeMap<_, _>>()
            };
            assert_eq!(states(&before), states(&after), "{name}");
        }
        (step.valid, step.reason.unwrap_or_default())
    };
    let far_place = skill(&mut env, &format!("place at the {}", label(&dest)));
    assert!(!far_place.0, "nothing held");
    env.step(&Action::Skill { id: id_of(e, &format!("navigate to the {}", label(&host))) }).unwrap();
    let (ok, why) = skill(&mut env, &format!("pick up the {category}"));
    assert!(!ok && why.contains("inside the closed") && why.contains("open it first"), "{why}");
    let (ok, why) = skill(&mut env, &format!("close the {}", label(&host)));
    assert!(!ok && why.contains("already closed"), "{why}");
    assert!(skill(&mut env, &format!("open the {}", label(&host))).0);
    assert!(skill(&mut env, &format!("pick up the {category}")).0);
    let (ok, why) = skill(&mut env, &format!("pick up the {category}"));
    assert!(!ok && why.contains("hands are full"), "{why}");
    if env.world_state().unwrap().objects[&dest].distance_m > praxis_house::rearrange::PLACE_RANGE_M {
        let (ok, why) = skill(&mut env, &format!("place at the {}", label(&dest)));
        assert!(!ok && why.contains("navigate to it first"), "{why}");
    }
    env.step(&Action::Skill { id: id_of(e, &format!("navigate to the {}", label(&dest))) }).unwrap();
    let (ok, why) = skill(&mut env, &format!("place at the {}", label(&dest)));
    assert!(ok, "{why}");
    assert_eq!(e.goal.as_ref().unwrap().eval(&env.world_state().unwrap()), Ok(true));
    // An item too far away for pick up: back at the start, nothing is within 1.5 m.
    let mut env = SkillEnv::new(house(), ActionLimits::default()).with_set(SkillSet::Rearrange);
    env.reset(&e.task(), 0).unwrap();
    if env.world_state().unwrap().objects[&x].distance_m > praxis_house::rearrange::PICK_RANGE_M {
        let (ok, why) = skill(&mut env, &format!("pick up the {category}"));
        assert!(!ok && why.contains("within 1.5 m"), "{why}");
    }
}

fn plan(steps: &[(u32, String)]) -> ScriptedReply {
    let steps: Vec<serde_json::Value> =
        steps.iter().map(|(id, name)| serde_json::json!({"action_id": id, "action_name": name})).collect();
    ScriptedReply::text(
        &serde_json::json!({"visual_state_description": "", "reasoning_and_reflection": "", "language_plan": "",
            "executable_plan": steps})
        .to_string(),
    )
}

#[test]
fn progress_latches_a_placement_that_is_later_undone() {
    // A several-object episode: the first item is placed, then picked up again, then the model stops. The goal's
    // first part held once, so progress is 1/n, though no part holds at the end (EB-Habitat's count).
    let e = pack()
        .episodes
        .iter()
        .find(|e| e.family == Family::known("LONG") && e.tags.contains(&"several".to_string()))
        .unwrap()
        .clone();
    let parts = placements(e.goal.as_ref().unwrap());
    let (x, dest) = parts[0].clone();
    let from = e.scene.object(&x).and_then(|o| match &o.support {
        Some(praxis_house::Support::On(h) | praxis_house::Support::Inside(h)) => Some(h.clone()),
        None => None,
    });
    let from = from.unwrap();
    let label = |id: &str| praxis_house::rearrange::receptacle_label(&e.scene, id);
    let category = e.scene.object(&x).unwrap().category.clone();
    let mut steps = Vec::new();
    if e.scene.object(&from).unwrap().is_open == Some(false) {
        steps.push(format!("open the {}", label(&from)));
    }
    let mut names = vec![format!("navigate to the {}", label(&from))];
    names.extend(steps);
    names.push(format!("pick up the {category}"));
    names.push(format!("navigate to the {}", label(&dest)));
    if e.scene.object(&dest).unwrap().is_open == Some(false) {
        names.push(format!("open the {}", label(&dest)));
    }
    names.push(format!("place at the {}", label(&dest)));
    names.push(format!("pick up the {category}"));
    let with_ids: Vec<(u32, String)> = names.iter().map(|n| (id_of(&e, n), n.clone())).collect();
    let replies = BTreeMap::from([(e.id.clone(), vec![plan(&with_ids), plan(&[])])]);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let report = runtime.block_on(async {
        let server =
            FakeModelServer::start(FakeMode::PerEpisode { replies }, Faults::default(), 0, false).await.unwrap();
        let options = RunOptions { record: RecordMode::None, ..RunOptions::new(house_envs()) };
        run_on_fake(&server.base_url(), std::slice::from_ref(&e), &ModelSettings::default(), dir.path(), &options).await
    });
    let r = &report.results[0];
    assert_eq!((r.w, r.steps, r.invalid_actions), (Some(false), names.len() as u32, 0), "{r:?}");
    let expected = 1.0 / parts.len() as f64;
    assert_eq!(r.progress, Some(expected), "{r:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_oracle_backed_fake_rearranges_through_http() {
    let episodes = per_subset(2);
    let mode = FakeMode::Oracle { episodes: episodes.clone(), shape: praxis_fake_server::ReplyShape::FencedJson };
    let server = FakeModelServer::start(mode, Faults::default(), 0, true).await.unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = RunOptions { concurrency: 4, ..RunOptions::new(house_envs()) };
    let report = run_on_fake(&server.base_url(), &episodes, &ModelSettings::default(), dir.path(), &options).await;
    assert_eq!(report.results.len(), 12);
    assert!(report.results.iter().all(|r| r.b && r.progress == Some(1.0)), "{:?}", report.results);
    // The model is shown the rearrangement list, receptacles by name.
    let text = server.recorded()[0].body["messages"][0]["content"][1]["text"].as_str().unwrap().to_string();
    assert!(text.contains("0: navigate to the ") && text.contains(": place at the "), "{text}");
}

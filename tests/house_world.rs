//! The built-in house world: conformance, a golden render, views a person can look at.

use praxis_envs::observation::hex;
use praxis_envs::{Action, Env, Task, check_env, rollout};
use praxis_house::{HouseConfig, HouseWorld, generate_scene};
use sha2::{Digest, Sha256};

use crate::support::{artefacts, calls_mini};

fn oracle_actions(episode: &praxis_episodes::Episode) -> Vec<Action> {
    let mut world = HouseWorld::new(HouseConfig::default());
    let mut oracle = episode.oracle();
    let run = rollout(&mut world, &mut oracle, &episode.task(), 0, episode.goal.as_ref(), episode.max_steps);
    run.steps.into_iter().map(|s| s.action).collect()
}

#[test]
fn passes_check_env_on_one_episode_of_every_family() {
    let pack = calls_mini();
    for family in praxis_episodes::generate::vigil_families() {
        let episode = pack.episodes.iter().find(|e| e.family == family && e.feasible).expect("a feasible episode");
        let mut actions = oracle_actions(episode);
        actions.pop(); // keep the report out: check_env sends its own after the hostile actions
        let mut make = || Ok(Box::new(HouseWorld::new(HouseConfig::default())) as Box<dyn Env>);
        let report =
            check_env(&mut make, &episode.task(), 7, &actions).unwrap_or_else(|e| panic!("{}: {e}", episode.id));
        assert_eq!(report.valid_steps, actions.len(), "{}: every oracle action is valid", episode.id);
    }
}

#[test]
fn bad_scenes_are_task_errors_not_panics() {
    let mut world = HouseWorld::new(HouseConfig::default());
    let task = Task { id: "x".into(), instruction: String::new(), scene: serde_json::json!({"rooms": "nope"}) };
    let err = world.reset(&task, 0).unwrap_err();
    assert!(err.to_string().contains("task x"), "{err}");
    let mut scene = serde_json::to_value(generate_scene(3, Some(1))).unwrap();
    scene["objects"][0]["category"] = serde_json::json!("spaceship");
    let task = Task { id: "y".into(), instruction: String::new(), scene };
    let err = world.reset(&task, 0).unwrap_err();
    assert!(err.to_string().contains("unknown category \"spaceship\""), "{err}");
}

/// A fixed scene renders to the same pixels and ids on every run and machine of this kind.
#[test]
fn golden_render() {
    let scene = generate_scene(42, Some(2));
    let task = Task { id: "golden".into(), instruction: String::new(), scene: serde_json::to_value(&scene).unwrap() };
    let mut world = HouseWorld::new(HouseConfig::default());
    let obs = world.reset(&task, 0).unwrap();
    let ids = world.id_buffer().unwrap();
    let id_bytes: Vec<u8> = ids.iter().flat_map(|v| v.to_le_bytes()).collect();
    let id_hash = hex(&Sha256::digest(&id_bytes));
    let visible: Vec<u16> = {
        let mut v: Vec<u16> = ids.iter().copied().filter(|i| *i != 0).collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    std::fs::write(artefacts("golden").join("golden.png"), obs.frame.to_png().unwrap()).unwrap();
    assert_eq!((obs.frame.width, obs.frame.height), (640, 480));
    assert!(!visible.is_empty(), "the golden view shows objects");
    assert_eq!(
        obs.frame.blake3_hex(),
        GOLDEN_FRAME,
        "frame changed: look at target/praxis-test-artefacts/golden/golden.png"
    );
    assert_eq!(id_hash, GOLDEN_IDS, "id buffer changed (visible ids {visible:?})");
}

/// A reset renders into the last episode's buffers: a world that ran another scene first gives the golden pixels
/// and ids too (a stale pixel or id left from the earlier scene would change the hashes).
#[test]
fn a_reset_after_another_episode_renders_the_golden_view() {
    let mut world = HouseWorld::new(HouseConfig::default());
    let other = generate_scene(7, Some(3));
    let task = Task { id: "other".into(), instruction: String::new(), scene: serde_json::to_value(&other).unwrap() };
    world.reset(&task, 0).unwrap();
    world.step(&Action::Navigate { direction: praxis_envs::Direction::TurnLeft, steps: 1 }).unwrap();
    let scene = generate_scene(42, Some(2));
    let task = Task { id: "golden".into(), instruction: String::new(), scene: serde_json::to_value(&scene).unwrap() };
    let obs = world.reset(&task, 0).unwrap();
    assert_eq!(obs.frame.blake3_hex(), GOLDEN_FRAME);
    let id_bytes: Vec<u8> = world.id_buffer().unwrap().iter().flat_map(|v| v.to_le_bytes()).collect();
    assert_eq!(hex(&Sha256::digest(&id_bytes)), GOLDEN_IDS);
}

const GOLDEN_FRAME: &str = "ccae097b3033c404d61b329ac82f5b97df0d7f526bf072ac799ffba5922a2622";
const GOLDEN_IDS: &str = "2a23b288f34974629ae5ae1b95d9b4de9f0fd425e7c88f808a924b4275d28013";

/// Writes the frames of a few oracle episodes (an open container, a held object, a switched device) to PNG.
#[test]
fn writes_views_for_people() {
    let pack = calls_mini();
    let dir = artefacts("views");
    let wanted = ["constraint:enclosed", "constraint:hands_full", "sequence:two_switches", "sequence:put_in"];
    let mut expected = std::collections::BTreeSet::new();
    for tag in wanted {
        let episode = pack.episodes.iter().find(|e| e.tags.iter().any(|t| t == tag));
        let episode = episode.unwrap_or_else(|| panic!("calls-mini has an episode tagged {tag}"));
        let mut world = HouseWorld::new(HouseConfig::default());
        let first = world.reset(&episode.task(), 0).unwrap();
        let mut write = |name: String, png: Vec<u8>| {
            std::fs::write(dir.join(&name), png).unwrap();
            expected.insert(name);
        };
        write(format!("{}-00.png", episode.id), first.frame.to_png().unwrap());
        for (i, action) in oracle_actions(episode).iter().enumerate() {
            let step = world.step(action).unwrap();
            assert!(step.valid, "{} step {i}: {action}: {:?}", episode.id, step.reason);
            write(format!("{}-{:02}.png", episode.id, i + 1), step.observation.frame.to_png().unwrap());
        }
    }
    let written: std::collections::BTreeSet<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(written, expected, "every view written, and nothing else in the folder");
    for name in &written {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 1000, "{name} is a real PNG");
    }
}

/// The built-in world with its labels on or off.
fn house_labelled(labels: bool) -> praxis_house::HouseWorld {
    let mut config = praxis_house::HouseConfig::default();
    config.render.labels = labels;
    praxis_house::HouseWorld::new(config)
}

/// The facts of a world state, without what depends on which pixels show an object (a label covers some).
fn facts(w: &praxis_envs::WorldState) -> praxis_envs::WorldState {
    let mut w = w.clone();
    for o in w.objects.values_mut() {
        o.view_point = None;
    }
    w
}

/// A description's lines without their pixel coordinates, sorted: where a label covered part of an object, the
/// nearest pixel that shows it moves when the label goes, and with it the object's place in the left-to-right
/// order.
fn words(text: &Option<String>) -> Vec<String> {
    let mut lines: Vec<String> = text
        .as_deref()
        .unwrap_or("")
        .lines()
        .map(|line| match line.split_once(" at (").and_then(|(head, tail)| Some((head, tail.split_once(')')?.1))) {
            Some((head, tail)) => format!("{head}{tail}"),
            None => line.to_string(),
        })
        .collect();
    lines.sort();
    lines
}

#[test]
fn labels_off_change_pixels_but_not_the_world_its_description_or_the_oracles_result() {
    let (mut frames_differ, mut episodes) = (0, 0);
    for e in crate::support::calls_mini().episodes.iter().step_by(3) {
        episodes += 1;
        let (mut on, mut off) = (house_labelled(true), house_labelled(false));
        let (a, b) = (on.reset(&e.task(), 1).unwrap(), off.reset(&e.task(), 1).unwrap());
        assert_eq!(words(&a.text), words(&b.text), "{}: the description is the world's, not the frame's", e.id);
        frames_differ += usize::from(a.frame != b.frame);
        assert_eq!(facts(&on.world_state().unwrap()), facts(&off.world_state().unwrap()), "{}", e.id);
        let goal = e.goal.as_ref();
        let with = rollout(&mut on, &mut crate::support::oracle(e), &e.task(), 1, goal, e.max_steps);
        let without = rollout(&mut off, &mut crate::support::oracle(e), &e.task(), 1, goal, e.max_steps);
        // The same goal and report: the oracle's clicks aim at the nearest visible pixel, which a label can move,
        // so its path may differ by a step (CR-023 of calls-mini: 12 steps with labels, 11 without).
        assert_eq!((without.goal_trace.last(), &without.report), (with.goal_trace.last(), &with.report), "{}", e.id);
    }
    assert!(frames_differ * 5 >= episodes * 4, "labels show in most first views: {frames_differ} of {episodes}");
}

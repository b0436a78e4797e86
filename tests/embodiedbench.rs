//! EmbodiedBench's own episodes: `praxis pack import-eb`, the exporter of EmbodiedBench's own order, and model runs
//! over HTTP through `--env py:praxis_sims.embodiedbench:EBAlfred` (and `:EBHabitat`) against the fake
//! `embodiedbench` package of python-bridge/fakes (a FAKE, written from EmbodiedBench's source and laid out as it
//! is, so the adapter loads it by EmbodiedBench's own class paths).

use std::collections::BTreeMap;
use std::path::Path;

use praxis_episodes::external::{EbSuite, External};
use praxis_episodes::{Family, read_pack, validate};
use praxis_fake_server::{FakeMode, FakeModelServer, Faults, ScriptedReply};
use serde_json::{Value, json};

use crate::support::{praxis, project_python, root};

/// `praxis` with the fake `embodiedbench` package importable and its episodes in `data`.
fn praxis_with_fake_eb(data: &Path) -> std::process::Command {
    let mut command = praxis();
    command.env("PYTHONPATH", root().join("python-bridge/fakes")).env("FAKE_EMBODIEDBENCH_DATA", data);
    command
}

/// The project's Python with praxis_sims and the fake `embodiedbench` importable and its episodes in `data`.
fn fake_eb_python(data: &Path) -> std::process::Command {
    let Some(python) = project_python() else { panic!("no .venv: run scripts/setup.sh") };
    let path =
        format!("{}:{}", root().join("python-bridge/python").display(), root().join("python-bridge/fakes").display());
    let mut command = std::process::Command::new(python);
    command.env("PYTHONPATH", path).env("FAKE_EMBODIEDBENCH_DATA", data);
    command
}

/// `python -m praxis_sims.eb_export` of the fake EB-Habitat's `subsets` into `out`.
fn export_habitat(data: &Path, subsets: &str, out: &Path) {
    let done = fake_eb_python(data)
        .args(["-m", "praxis_sims.eb_export", "--suite", "habitat", "--subsets", subsets, "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
}

/// The fake EB-ALFRED env's global list (ids are positions; see its GLOBAL_SKILLS).
const FIND_APPLE: u32 = 0;
const FIND_FRIDGE: u32 = 1;
const PICK_APPLE: u32 = 5;
const PUT_DOWN: u32 = 7;
const OPEN_FRIDGE: u32 = 9;
/// The first of the scene part EB-ALFRED appends per episode: `find a Cabinet_2`, then open and close.
const FIND_CABINET_2: u32 = 16;
const OPEN_CABINET_2: u32 = 17;

fn splits() -> Value {
    json!({
        "base": [
            {"task": "pick_and_place_simple-Apple-None-Cabinet-1/trial_T0", "repeat_idx": 0,
             "instruction": "Put an apple in the second cabinet.",
             "fake_plan": ["find a Apple", "pick up the Apple", "find a Cabinet_2", "open the Cabinet_2",
                           "put down the object in hand"],
             "fake_instances": ["Cabinet_2"]},
            {"task": "pick_and_place_simple-Apple-None-Fridge-2/trial_T1", "repeat_idx": 1,
             "instruction": "Put an apple in the fridge.",
             "fake_plan": ["find a Apple", "pick up the Apple", "find a Fridge", "open the Fridge",
                           "put down the object in hand"],
             "fake_crash_at_step": 2},
            {"task": "pick_and_place_simple-Fridge-None-None-2/trial_T3", "repeat_idx": 0,
             "instruction": "Open the fridge.",
             "fake_plan": ["find a Fridge", "open the Fridge"]}
        ],
        "long_horizon": [
            {"task": "pick_heat_then_place_in_recep-Apple-None-Fridge-3/trial_T2", "repeat_idx": 2,
             "instruction": "Put a cold apple in the fridge.",
             "fake_plan": ["find a Fridge", "open the Fridge"]}
        ],
        "oct21": []
    })
}

fn plan(steps: &[(u32, &str)]) -> ScriptedReply {
    let steps: Vec<Value> = steps.iter().map(|(id, name)| json!({"action_id": id, "action_name": name})).collect();
    ScriptedReply::text(
        &json!({
            "visual_state_description": "a kitchen",
            "reasoning_and_reflection": "follow the task",
            "language_plan": "as listed",
            "executable_plan": steps
        })
        .to_string(),
    )
}

fn import(dir: &Path, splits: &Value, suite: &str) -> std::path::PathBuf {
    let file = dir.join(format!("splits-{suite}.json"));
    std::fs::write(&file, splits.to_string()).unwrap();
    let pack = dir.join(format!("eb-{suite}.jsonl"));
    let out =
        praxis().args(["pack", "import-eb"]).arg(&file).args(["--suite", suite, "--out"]).arg(&pack).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("wrote 4 episodes") && stdout.contains("skipped (no subset of EB-"), "{stdout}");
    pack
}

/// The test splits imported as an EB-Alfred pack in `dir`, with the fake's dataset there too.
fn alfred_pack(dir: &Path) -> std::path::PathBuf {
    let pack = import(dir, &splits(), "alfred");
    std::fs::create_dir_all(dir.join("eb_alfred")).unwrap();
    std::fs::write(dir.join("eb_alfred/splits.json"), splits().to_string()).unwrap();
    pack
}

#[test]
fn import_eb_makes_a_valid_pack_that_keeps_each_subset_and_index() {
    let dir = tempfile::tempdir().unwrap();
    let pack_path = import(dir.path(), &splits(), "alfred");
    let pack = read_pack(&pack_path).unwrap();
    assert_eq!(validate(&pack), vec![], "the imported pack validates");
    let ids: Vec<&str> = pack.episodes.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        ["eb-alfred-base-0000", "eb-alfred-base-0001", "eb-alfred-base-0002", "eb-alfred-long_horizon-0000"]
    );
    let families: Vec<Family> = pack.episodes.iter().map(|e| e.family.clone()).collect();
    assert_eq!(families, [Family::known("BASE"), Family::known("BASE"), Family::known("BASE"), Family::known("LONG")]);
    let places = [("base", 0, 0), ("base", 1, 1), ("base", 2, 0), ("long_horizon", 0, 2)];
    for (e, (subset, index, repeat)) in pack.episodes.iter().zip(places) {
        let Some(External::Embodiedbench(r)) = &e.external else { panic!("{} has no reference", e.id) };
        assert_eq!((r.suite, r.eval_set.as_str(), r.index), (EbSuite::Alfred, subset, index));
        assert_eq!(r.entry["repeat_idx"], repeat, "the splits entry is kept as it was");
        assert_eq!(
            (e.interface.clone(), e.max_steps, e.max_invalid),
            (praxis_episodes::import_eb::SKILLS, 30, Some(10))
        );
    }
    // `pack validate` agrees, and `pack show` prints the reference.
    let out = praxis().args(["pack", "validate"]).arg(&pack_path).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stdout));
    let out =
        praxis().args(["pack", "show"]).arg(&pack_path).args(["--episode", "eb-alfred-base-0001"]).output().unwrap();
    let shown = String::from_utf8_lossy(&out.stdout);
    assert!(shown.contains(r#""eval_set":"base","index":1"#) && shown.contains("goal: task_success"), "{shown}");

    // Bad splits files name the place and the fix.
    let bad = dir.path().join("bad.json");
    for (text, expected) in [
        (r#"{"base": [{"task": "t", "repeat_idx": 0}]}"#, "base[0]: has no \"instruction\""),
        (r#"{"base": {"task": "t"}}"#, "base: must be a list"),
        (r#"{"train": []}"#, "no subset of EB-alfred"),
        ("[1, 2", "not JSON"),
    ] {
        std::fs::write(&bad, text).unwrap();
        let out = praxis()
            .args(["pack", "import-eb"])
            .arg(&bad)
            .args(["--suite", "alfred", "--out"])
            .arg(dir.path().join("x.jsonl"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && stderr.contains("bad.json") && stderr.contains(expected), "{text}: {stderr}");
    }
}

fn log_lines(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn a_model_runs_eb_alfred_episodes_through_the_adapter_with_the_ids_it_chose_and_a_crash_errors_one_episode() {
    let dir = tempfile::tempdir().unwrap();
    let pack = alfred_pack(dir.path());
    let log = dir.path().join("calls.jsonl");
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let fridge = plan(&[(FIND_FRIDGE, "find a Fridge"), (OPEN_FRIDGE, "open the Fridge")]);
    let replies = BTreeMap::from([
        // The third skill is not the plan's next one: it fails, and the model is asked again.
        (
            "eb-alfred-base-0000".to_string(),
            vec![
                plan(&[
                    (FIND_APPLE, "find a Apple"),
                    (PICK_APPLE, "pick up the Apple"),
                    (OPEN_FRIDGE, "open the Fridge"),
                ]),
                plan(&[
                    (FIND_CABINET_2, "find a Cabinet_2"),
                    (OPEN_CABINET_2, "open the Cabinet_2"),
                    (PUT_DOWN, "put down the object in hand"),
                ]),
            ],
        ),
        // The simulator crashes at the second step.
        (
            "eb-alfred-base-0001".to_string(),
            vec![plan(&[(FIND_APPLE, "find a Apple"), (PICK_APPLE, "pick up the Apple")])],
        ),
        ("eb-alfred-base-0002".to_string(), vec![fridge.clone()]),
        ("eb-alfred-long_horizon-0000".to_string(), vec![fridge]),
    ]);
    let server =
        runtime.block_on(FakeModelServer::start(FakeMode::PerEpisode { replies }, Faults::default(), 0, true)).unwrap();
    let out_dir = dir.path().join("run");
    let out = praxis_with_fake_eb(dir.path())
        .arg("run")
        .arg(&pack)
        .args(["--env", "py:praxis_sims.embodiedbench:EBAlfred"])
        .args(["--model-url", &server.base_url(), "--model", "fake", "--concurrency", "1", "--env-pool", "1"])
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "exit 3: the run finished with an errored episode\n{stdout}\n{stderr}");

    // The exact ids praxis sent, episode by episode in the order they ran (the runner's order is not the pack's).
    let calls = log_lines(&log);
    let mut sent: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    let mut current = String::new();
    let mut inits = Vec::new();
    for c in &calls {
        if let (Some(subset), Some(index)) = (c["reset"].as_str(), c["index"].as_u64()) {
            current = format!("{subset}-{index}");
            sent.entry(current.clone()).or_default();
        } else if let Some(id) = c["step"].as_u64() {
            sent.entry(current.clone()).or_default().push(id);
        } else if let Some(subset) = c["init"].as_str() {
            inits.push(subset.to_string());
        }
    }
    let ids = |list: &[u32]| list.iter().map(|&i| u64::from(i)).collect::<Vec<u64>>();
    let expected = BTreeMap::from([
        ("base-0".to_string(), ids(&[FIND_APPLE, PICK_APPLE, OPEN_FRIDGE, FIND_CABINET_2, OPEN_CABINET_2, PUT_DOWN])),
        ("base-1".to_string(), ids(&[FIND_APPLE, PICK_APPLE])),
        ("base-2".to_string(), ids(&[FIND_FRIDGE, OPEN_FRIDGE])),
        ("long_horizon-0".to_string(), ids(&[FIND_FRIDGE, OPEN_FRIDGE])),
    ]);
    assert_eq!(sent, expected, "{calls:?}");
    // Each EB env was closed: the crashed one when praxis dropped it (the runner then makes a fresh one; see
    // runner::env_pool_caps_the_envs_alive_and_an_env_that_errored_is_replaced), the others at the end.
    let closes = calls.iter().filter(|c| c.get("close").is_some()).count();
    assert_eq!(closes, inits.len(), "{calls:?}");

    // What the model saw: the env's own list (its scene part too) and its feedback, word for word.
    let recorded = server.recorded();
    assert_eq!(recorded.len(), 5);
    let bodies = |id: &str| -> Vec<String> {
        recorded.iter().filter(|r| r.episode.as_deref() == Some(id)).map(|r| r.body.to_string()).collect()
    };
    let first = bodies("eb-alfred-base-0000");
    assert!(first[0].contains("16: find a Cabinet_2") && first[0].contains("0: find a Apple"), "{}", first[0]);
    assert!(first[1].contains("Last action executed successfully."), "{}", first[1]);
    assert!(first[1].contains("Last action is invalid. The fake cannot open the Fridge now."), "{}", first[1]);
    let other = bodies("eb-alfred-base-0002");
    assert!(!other[0].contains("Cabinet_2"), "the list is refreshed per episode");
    assert!(!other[0].contains("Last action"), "no history carried over from another episode");

    // Scores: success and progress from EmbodiedBench's verdict; the crash errors its episode only.
    let rows: Vec<Value> = std::fs::read_to_string(out_dir.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let row = |id: &str| rows.iter().find(|r| r["id"] == id).unwrap_or_else(|| panic!("no row {id}: {rows:?}"));
    let first = row("eb-alfred-base-0000");
    let counts = (first["w"].as_bool(), first["steps"].as_u64(), first["invalid_actions"].as_u64());
    assert_eq!(counts, (Some(true), Some(6), Some(1)), "{first}");
    assert_eq!(first["progress"], 1.0);
    let crashed = row("eb-alfred-base-0001");
    let error = crashed["error"].as_str().unwrap_or_default();
    assert!(error.contains("crashed at step 2") && error.contains("Traceback"), "{crashed}");
    assert_eq!(row("eb-alfred-base-0002")["w"], true);
    assert_eq!(row("eb-alfred-long_horizon-0000")["w"], true);
    assert!(stdout.contains("SR"), "the suite table: {stdout}");
}

/// The fake EB-Habitat env's list (one for every episode; see its SKILLS).
const NAV_SOFA: u32 = 3;
const NAV_FRIDGE: u32 = 4;
const PICK_APPLE_HAB: u32 = 6;
const PLACE_SOFA: u32 = 12;
const OPEN_FRIDGE_HAB: u32 = 15;

/// The fake's dataset files (in file order, three scenes), and the plan that solves each episode.
/// A plan: skill ids with their names.
type Plan = Vec<(u32, &'static str)>;

fn habitat_dataset(data: &Path) -> BTreeMap<String, (&'static str, Plan)> {
    let base = [
        (
            "b0",
            "s1",
            "Move the apple to the sofa.",
            vec![
                (NAV_FRIDGE, "navigate to the refrigerator"),
                (PICK_APPLE_HAB, "pick up the apple"),
                (NAV_SOFA, "navigate to the sofa"),
                (PLACE_SOFA, "place at the sofa"),
            ],
        ),
        (
            "b1",
            "s2",
            "Open the fridge.",
            vec![(NAV_FRIDGE, "navigate to the refrigerator"), (OPEN_FRIDGE_HAB, "open the refrigerator")],
        ),
        ("b2", "s1", "Go to the sofa.", vec![(NAV_SOFA, "navigate to the sofa")]),
        ("b3", "s3", "Visit the fridge.", vec![(NAV_FRIDGE, "navigate to the refrigerator")]),
        (
            "b4",
            "s2",
            "Take the apple.",
            vec![(NAV_FRIDGE, "navigate to the refrigerator"), (PICK_APPLE_HAB, "pick up the apple")],
        ),
    ];
    let spatial = [("p0", "s1", "Go to the seat left of the table.", vec![(NAV_SOFA, "navigate to the sofa")])];
    std::fs::create_dir_all(data.join("eb_habitat")).unwrap();
    let mut plans = BTreeMap::new();
    for (subset, list) in [("base", &base[..]), ("spatial_relationship", &spatial[..])] {
        let entries: Vec<Value> = list
            .iter()
            .map(|(id, scene, text, plan)| {
                plans.insert(text.to_string(), (*id, plan.clone()));
                let names: Vec<&str> = plan.iter().map(|(_, n)| *n).collect();
                json!({"episode_id": id, "scene_id": scene, "instruction": text, "fake_plan": names})
            })
            .collect();
        std::fs::write(data.join(format!("eb_habitat/{subset}.json")), Value::from(entries).to_string()).unwrap();
    }
    plans
}

fn import_habitat(dir: &Path, splits: &Path, name: &str) -> std::path::PathBuf {
    import_splits(dir, splits, "habitat", name)
}

/// `praxis pack import-eb` of the splits file `splits` of `suite` into `dir/NAME.jsonl`.
fn import_splits(dir: &Path, splits: &Path, suite: &str, name: &str) -> std::path::PathBuf {
    let pack = dir.join(format!("{name}.jsonl"));
    let out =
        praxis().args(["pack", "import-eb"]).arg(splits).args(["--suite", suite, "--out"]).arg(&pack).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    pack
}

/// A pack of the first episode of `pack`.
fn first_line(pack: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(pack).unwrap();
    let one = pack.with_extension("first.jsonl");
    std::fs::write(&one, format!("{}\n", text.lines().next().unwrap())).unwrap();
    one
}

/// A pack of these lines.
fn pack_of(lines: &[&str], dir: &Path, name: &str) -> std::path::PathBuf {
    let path = dir.join(format!("{name}.jsonl"));
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

fn results(out_dir: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(out_dir.join("results.jsonl")).unwrap_or_default();
    text.lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn eb_habitat_runs_in_the_envs_own_order_and_a_pack_in_file_order_or_past_the_end_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    let plans = habitat_dataset(data);

    // 1. A splits file in the dataset file's order: the env shuffles, so the first episode it loads is another.
    let file_order = json!({
        "base": std::fs::read_to_string(data.join("eb_habitat/base.json")).map(|t| serde_json::from_str::<Value>(&t).unwrap()).unwrap(),
    });
    let file_order_path = data.join("file-order.json");
    std::fs::write(&file_order_path, file_order.to_string()).unwrap();
    let pack = first_line(&import_habitat(data, &file_order_path, "file-order"));
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let server = runtime
        .block_on(FakeModelServer::start(
            FakeMode::Scripted { replies: vec![plan(&[])], cycle: true },
            Faults::default(),
            0,
            false,
        ))
        .unwrap();
    let model = ["--model-url", &server.base_url(), "--model", "fake"];
    let out = praxis_with_fake_eb(data)
        .arg("run")
        .arg(&pack)
        .args(["--env", "py:praxis_sims.embodiedbench:EBHabitat"])
        .args(model)
        .arg("--out")
        .arg(data.join("run-file-order"))
        .output()
        .unwrap();
    let rows = results(&data.join("run-file-order"));
    let error = rows.first().and_then(|r| r["error"].as_str()).unwrap_or_default().to_string();
    assert!(
        error.contains("loaded another episode at base[0]")
            && error.contains("'Move the apple to the sofa.'")
            && error.contains("eb_export"),
        "{error}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(server.recorded().len(), 0, "the model is not asked about an episode the env did not load");

    // 2. The exporter walks the env's own order; its file imports and runs to SR 1 with a model that answers
    //    each instruction's ids. The pack keeps the last three base episodes and the spatial one, so the adapter
    //    walks base forward past two.
    let splits = data.join("splits-habitat.json");
    export_habitat(data, "base,spatial_relationship", &splits);
    let exported: Value = serde_json::from_str(&std::fs::read_to_string(&splits).unwrap()).unwrap();
    let order: Vec<&str> =
        exported["base"].as_array().unwrap().iter().map(|e| e["episode_id"].as_str().unwrap()).collect();
    assert_ne!(order, ["b0", "b1", "b2", "b3", "b4"], "habitat-lab's iterator shuffles: {order:?}");
    let pack = import_habitat(data, &splits, "exported");
    let kept: Vec<&str> = std::fs::read_to_string(&pack).unwrap().leak().lines().skip(2).collect();
    let pack = data.join("exported-four.jsonl");
    std::fs::write(&pack, kept.join("\n") + "\n").unwrap();
    let mut replies = BTreeMap::new();
    for line in &kept {
        let e: Value = serde_json::from_str(line).unwrap();
        let (_, steps) = &plans[e["instruction"].as_str().unwrap()];
        replies.insert(e["id"].as_str().unwrap().to_string(), vec![plan(steps)]);
    }
    let server = runtime
        .block_on(FakeModelServer::start(FakeMode::PerEpisode { replies }, Faults::default(), 0, false))
        .unwrap();
    std::fs::remove_file(data.join("calls.jsonl")).unwrap();
    let out_dir = data.join("run");
    let out = praxis_with_fake_eb(data)
        .arg("run")
        .arg(&pack)
        .args(["--env", "py:praxis_sims.embodiedbench:EBHabitat"])
        .args(["--model-url", &server.base_url(), "--model", "fake", "--concurrency", "2"])
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("SR = 1.000"), "{stdout}");
    let rows = results(&out_dir);
    assert_eq!(rows.len(), 4);
    assert!(rows.iter().all(|r| r["w"] == true && r["progress"] == 1.0), "{rows:?}");
    let calls = log_lines(&data.join("calls.jsonl"));
    let mut resets: Vec<(String, u64)> =
        calls.iter().filter_map(|c| Some((c["reset"].as_str()?.to_string(), c["index"].as_u64()?))).collect();
    resets.sort();
    let expected: Vec<(String, u64)> =
        vec![("base".into(), 2), ("base".into(), 3), ("base".into(), 4), ("spatial_relationship".into(), 0)];
    assert_eq!(resets, expected, "{calls:?}");
    assert!(
        calls.iter().all(|c| c.get("seed").is_none()),
        "EmbodiedBench never seeds, and nor does the adapter unasked"
    );
    assert!(calls.iter().filter(|c| c.get("init").is_some()).all(|c| c["recording"] == false), "{calls:?}");

    // Seeding is the user's choice, through --env-args.
    let seeded = data.join("run-seeded");
    let server = runtime
        .block_on(FakeModelServer::start(
            FakeMode::Scripted { replies: vec![plan(&[])], cycle: true },
            Faults::default(),
            0,
            false,
        ))
        .unwrap();
    let out = praxis_with_fake_eb(data)
        .arg("run")
        .arg(pack_of(&kept[3..], data, "spatial"))
        .args(["--env", "py:praxis_sims.embodiedbench:EBHabitat", "--env-args", r#"{"seed_episodes": true}"#])
        .args(["--model-url", &server.base_url(), "--model", "fake"])
        .arg("--out")
        .arg(&seeded)
        .output()
        .unwrap();
    assert!(out.status.success(), "{:?}\n{}", results(&seeded), String::from_utf8_lossy(&out.stderr));
    assert!(log_lines(&data.join("calls.jsonl")).iter().any(|c| c.get("seed").is_some()));

    // 3. An index past the end is refused (EBHabEnv itself would cycle into another episode).
    let past: Vec<String> = kept[3..]
        .iter()
        .map(|l| {
            l.replace(r#""index":0"#, r#""index":1"#).replace("spatial_relationship-0000", "spatial_relationship-0001")
        })
        .collect();
    let past_pack = data.join("past-the-end.jsonl");
    std::fs::write(&past_pack, past.join("\n") + "\n").unwrap();
    let out = praxis_with_fake_eb(data)
        .arg("run")
        .arg(&past_pack)
        .args(["--env", "py:praxis_sims.embodiedbench:EBHabitat"])
        .args(["--model-url", &server.base_url(), "--model", "fake"])
        .arg("--out")
        .arg(data.join("run-past"))
        .output()
        .unwrap();
    let rows = results(&data.join("run-past"));
    let error = rows.first().and_then(|r| r["error"].as_str()).unwrap_or_default().to_string();
    assert!(
        error.contains("spatial_relationship has 1 episodes, no index 1"),
        "{error}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // The built-in world cannot load another harness's episode: each is errored with the reason, nothing panics.
    let out = praxis()
        .arg("run")
        .arg(&pack)
        .args(["--policy", "random", "--out"])
        .arg(dir.path().join("house"))
        .output()
        .unwrap();
    let text = std::fs::read_to_string(dir.path().join("house/results.jsonl")).unwrap_or_default();
    let errored = text.lines().filter(|l| l.contains(r#""outcome":"errored""#)).count();
    assert_eq!(errored, 4, "{text}\n{}", String::from_utf8_lossy(&out.stderr));
}

/// `average_json_values(dir, selected_key=None)` of EmbodiedBench's summarize_result.py, written here from its
/// behaviour: every `*.json` in the folder, string values skipped, one-element lists unwrapped, each key's mean.
const AVERAGE_JSON_VALUES: &str = r#"
import glob, json, os, sys
sums, counts = {}, {}
for path in glob.glob(os.path.join(sys.argv[1], "*.json")):
    for key, value in json.load(open(path)).items():
        if isinstance(value, str):
            continue
        if isinstance(value, list) and len(value) == 1:
            value = value[0]
        sums[key] = sums.get(key, 0.0) + value
        counts[key] = counts.get(key, 0) + 1
print(json.dumps({key: sums[key] / counts[key] for key in sums}))
"#;

#[test]
fn summary_in_embodiedbench_layout_matches_its_summarizer_and_its_progress_rule() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    let plans = habitat_dataset(data);
    let Some(python) = project_python() else { panic!("no .venv: run scripts/setup.sh") };
    let splits = data.join("splits.json");
    export_habitat(data, "base", &splits);
    let pack = import_habitat(data, &splits, "base");
    // Five endings: solved; solved after a reply that is no JSON; one skill, then an empty plan (EmbodiedBench
    // records progress 0); ten replies that are no JSON (the cap: progress 0); a wrong skill, then solved.
    let mut episodes: Vec<(String, Vec<(u32, &str)>)> = std::fs::read_to_string(&pack)
        .unwrap()
        .lines()
        .map(|l| {
            let e: Value = serde_json::from_str(l).unwrap();
            (e["id"].as_str().unwrap().to_string(), plans[e["instruction"].as_str().unwrap()].1.clone())
        })
        .collect();
    episodes.sort_by_key(|(id, steps)| (std::cmp::Reverse(steps.len()), id.clone()));
    let garbage = ScriptedReply::text("I would go to the fridge.");
    let (partial, capped) = (episodes[0].0.clone(), episodes[1].0.clone());
    let mut replies = BTreeMap::new();
    replies.insert(partial.clone(), vec![plan(&episodes[0].1[..1]), plan(&[])]);
    replies.insert(capped.clone(), vec![garbage.clone()]);
    replies.insert(episodes[2].0.clone(), vec![garbage, plan(&episodes[2].1)]);
    replies.insert(episodes[3].0.clone(), vec![plan(&[(PLACE_SOFA, "place at the sofa")]), plan(&episodes[3].1)]);
    replies.insert(episodes[4].0.clone(), vec![plan(&episodes[4].1)]);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let server = runtime
        .block_on(FakeModelServer::start(FakeMode::PerEpisode { replies }, Faults::default(), 0, false))
        .unwrap();
    let run = data.join("run");
    let out = praxis_with_fake_eb(data)
        .arg("run")
        .arg(&pack)
        .args(["--env", "py:praxis_sims.embodiedbench:EBHabitat"])
        .args(["--model-url", &server.base_url(), "--model", "fake", "--concurrency", "2"])
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows = results(&run);
    let row = |id: &str| rows.iter().find(|r| r["id"] == id).unwrap().clone();
    assert_eq!((row(&partial)["w"].clone(), row(&partial)["progress"].clone()), (json!(false), json!(0.0)));
    assert_eq!((row(&capped)["invalid_actions"].clone(), row(&capped)["progress"].clone()), (json!(10), json!(0.0)));

    let eb = data.join("eb");
    let out = praxis().arg("summary").arg(&run).args(["--format", "embodiedbench", "--out"]).arg(&eb).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && stdout.contains("base"), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    let index = |id: &str| id.rsplit('-').next().unwrap().parse::<u32>().unwrap() + 1;
    let record = |id: &str| -> Value {
        let file = eb.join(format!("base/results/episode_{}_final_res.json", index(id)));
        serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap()
    };
    let p = record(&partial);
    assert_eq!(
        (p["empty_plan"].clone(), p["task_progress"].clone(), p["num_steps"].clone()),
        (json!(1), json!(0.0), json!(1))
    );
    let c = record(&capped);
    assert_eq!(
        (c["planner_output_error"].clone(), c["num_steps"].clone(), c["num_invalid_action_ratio"].clone()),
        (json!(10), json!(0), json!(0.0))
    );
    let f = record(&episodes[3].0);
    assert_eq!((f["task_success"].clone(), f["num_invalid_actions"].clone()), (json!(1.0), json!(1)));

    // The summary is, key for key, what EmbodiedBench's summarizer computes over the same files.
    let theirs = std::process::Command::new(&python)
        .args(["-c", AVERAGE_JSON_VALUES])
        .arg(eb.join("base/results"))
        .output()
        .unwrap();
    assert!(theirs.status.success(), "{}", String::from_utf8_lossy(&theirs.stderr));
    let theirs: BTreeMap<String, f64> = serde_json::from_slice(&theirs.stdout).unwrap();
    let ours: BTreeMap<String, f64> =
        serde_json::from_str(&std::fs::read_to_string(eb.join("base/summary.json")).unwrap()).unwrap();
    assert_eq!(ours.keys().collect::<Vec<_>>(), theirs.keys().collect::<Vec<_>>());
    for (key, value) in &ours {
        assert!((value - theirs[key]).abs() < 1e-12, "{key}: {value} vs {}", theirs[key]);
    }
    assert_eq!(ours["task_success"], 0.6);
}

#[test]
fn embodiedbench_protocol_requests_are_what_its_planner_sends_in_both_suites() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    // The request of one turn (no chat history, so each turn is one request of its own).
    let expected = |mut spec: Value| -> Value {
        spec["turns"] = json!([{"history": spec["history"].take(), "reply": ""}]);
        planner_requests(data, &spec).remove(0)
    };
    // EB-ALFRED, the Qwen2-VL-7B client (PNG bytes labelled JPEG): a fenced reply (strict JSON: an invalid action
    // and no history line), a plan whose second skill fails, then the rest.
    std::fs::create_dir_all(data.join("eb_alfred")).unwrap();
    let alfred = json!({"long_horizon": [{"task": "t/trial_T0", "repeat_idx": 0, "instruction": "Chill an apple.",
        "fake_plan": ["find a Apple", "pick up the Apple", "find a Fridge", "open the Fridge"]}]});
    std::fs::write(data.join("eb_alfred/splits.json"), alfred.to_string()).unwrap();
    let pack = import_suite(data, &alfred, "alfred");
    let fenced = ScriptedReply::text(&format!("```json\n{}\n```", first_text(&plan(&[(FIND_APPLE, "find a Apple")]))));
    let replies = BTreeMap::from([(
        "eb-alfred-long_horizon-0000".to_string(),
        vec![
            fenced,
            plan(&[(FIND_APPLE, "find a Apple"), (OPEN_FRIDGE, "open the Fridge")]),
            plan(&[
                (PICK_APPLE, "pick up the Apple"),
                (FIND_FRIDGE, "find a Fridge"),
                (OPEN_FRIDGE, "open the Fridge"),
            ]),
        ],
    )]);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let server =
        runtime.block_on(FakeModelServer::start(FakeMode::PerEpisode { replies }, Faults::default(), 0, true)).unwrap();
    let run = data.join("run-alfred");
    let out = praxis_with_fake_eb(data)
        .arg("run")
        .arg(&pack)
        .args(["--env", "py:praxis_sims.embodiedbench:EBAlfred", "--protocol", "embodiedbench"])
        .args(["--model-url", &server.base_url(), "--model", "Qwen/Qwen2-VL-7B-Instruct"])
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows = results(&run);
    assert_eq!((rows[0]["w"].clone(), rows[0]["invalid_actions"].clone()), (json!(true), json!(2)), "{rows:?}");
    let actions = fake_list(data, "embodiedbench.envs.eb_alfred.EBAlfEnv", "GLOBAL_SKILLS");
    let turn = |history: Value| {
        json!({"suite": "alfred", "subset": "long_horizon", "actions": actions, "instruction": "Chill an apple.",
               "history": history, "n_shots": 10, "client": "qwen2-vl-7b"})
    };
    let sent: Vec<Value> = server.recorded().iter().map(|r| labelled(&r.body).0).collect();
    assert_eq!(sent.len(), 3);
    assert_eq!(sent[0], expected(turn(json!([]))), "the first turn");
    assert_eq!(sent[1], expected(turn(json!([]))), "a reply it could not read adds nothing to the history");
    let history = json!([
        [FIND_APPLE, "Last action executed successfully."],
        [OPEN_FRIDGE, "Last action is invalid. The fake cannot open the Fridge now."]
    ]);
    assert_eq!(sent[2], expected(turn(history)), "a turn after feedback");
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(run.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["actor"]["prompt_version"], "embodiedbench", "{manifest}");
    assert_eq!(manifest["actor"]["settings"]["protocol"]["options"]["client"], "qwen2-vl-7b", "{manifest}");

    // EB-Habitat, the gpt client (the PNG as labelled): the first turn and one after feedback.
    let plans = habitat_dataset(data);
    let splits = data.join("splits-hab.json");
    export_habitat(data, "base", &splits);
    let instruction = "Open the fridge.";
    let all = import_habitat(data, &splits, "hab");
    let line = std::fs::read_to_string(&all).unwrap().lines().find(|l| l.contains(instruction)).unwrap().to_string();
    let id = serde_json::from_str::<Value>(&line).unwrap()["id"].as_str().unwrap().to_string();
    let pack = pack_of(&[&line], data, "hab-fridge");
    let wrong = plan(&[(NAV_FRIDGE, "navigate to the refrigerator"), (PLACE_SOFA, "place at the sofa")]);
    let replies = BTreeMap::from([(id.clone(), vec![wrong, plan(&plans[instruction].1[1..])])]);
    let server =
        runtime.block_on(FakeModelServer::start(FakeMode::PerEpisode { replies }, Faults::default(), 0, true)).unwrap();
    let run = data.join("run-habitat");
    let out = praxis_with_fake_eb(data)
        .arg("run")
        .arg(&pack)
        .args(["--env", "py:praxis_sims.embodiedbench:EBHabitat", "--protocol", "embodiedbench"])
        .args(["--model-url", &server.base_url(), "--model", "gpt-4o-mini"])
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(results(&run)[0]["w"], true);
    let actions = fake_list(data, "embodiedbench.envs.eb_habitat.EBHabEnv", "SKILLS");
    let turn = |history: Value| {
        json!({"suite": "habitat", "subset": "base", "actions": actions, "instruction": instruction,
               "history": history, "n_shots": 10, "client": "gpt"})
    };
    let sent: Vec<Value> = server.recorded().iter().map(|r| labelled(&r.body).0).collect();
    assert_eq!(sent[0], expected(turn(json!([]))), "the first turn");
    let history = json!([
        [NAV_FRIDGE, "Last action executed successfully."],
        [PLACE_SOFA, "Last action is invalid. The fake cannot place here, or holds nothing."]
    ]);
    assert_eq!(sent[1], expected(turn(history)), "a turn after feedback");

    // The same episode under praxis's own protocol: the fingerprints name what makes the two runs incomparable.
    let replies = BTreeMap::from([(id.clone(), vec![plan(&plans[instruction].1)])]);
    let server_2 =
        runtime.block_on(FakeModelServer::start(FakeMode::PerEpisode { replies }, Faults::default(), 0, true)).unwrap();
    let own = data.join("run-habitat-praxis");
    let out = praxis_with_fake_eb(data)
        .arg("run")
        .arg(&pack)
        .args(["--env", "py:praxis_sims.embodiedbench:EBHabitat"])
        .args(["--model-url", &server_2.base_url(), "--model", "gpt-4o-mini", "--out"])
        .arg(&own)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = praxis().arg("compare").arg(&run).arg(&own).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for line in [
        "- protocol: embodiedbench (gpt client) (run 1) vs praxis (run 2)",
        "- image: png (run 1) vs jpeg (run 2)",
        "- top_p: not sent (run 1) vs 0.95 (run 2)",
        "- guided_decoding: json_schema embodied_planning (run 1) vs json_schema (a plan, for skill episodes) (run 2)",
    ] {
        assert!(text.contains(line), "{line}: {text}");
    }
    let out = praxis().arg("summary").arg(&run).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("examples 10 shots") && text.contains("temperature 0 · thinking not sent"), "{text}");

    // A model name EmbodiedBench does not know is refused before any episode, naming the fix.
    let out = praxis_with_fake_eb(data)
        .arg("run")
        .arg(&pack)
        .args(["--env", "py:praxis_sims.embodiedbench:EBHabitat", "--protocol", "embodiedbench"])
        .args(["--model-url", &server.base_url(), "--model", "capek-0.5", "--out"])
        .arg(data.join("run-unknown"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains(r#"{"client": "qwen2-vl-7b"}"#), "{stderr}");
}

/// The text of a scripted reply.
fn first_text(reply: &ScriptedReply) -> String {
    reply.body["choices"][0]["message"]["content"].as_str().unwrap().to_string()
}

/// Imports a splits file of `suite` without the counts check of [`import`].
fn import_suite(dir: &Path, splits: &Value, suite: &str) -> std::path::PathBuf {
    let file = dir.join(format!("splits-{suite}-one.json"));
    std::fs::write(&file, splits.to_string()).unwrap();
    import_splits(dir, &file, suite, &format!("eb-{suite}-one"))
}

/// Every request of one episode as EmbodiedBench's planner and client would send it, written here from their
/// behaviour (`VLMPlanner.process_prompt` and `get_message`, `RemoteModel`'s client paths) over the fake package's
/// texts: argv[1] is `{suite, subset, actions, instruction, n_shots, client, chat_history, multistep,
/// language_only, turns: [{history, reply}]}`; it prints one request per turn (images by their data URL's label).
const PLANNER_CONVERSATION: &str = r###"
import json, os, sys
import embodiedbench.evaluator.config.system_prompts as prompts
from embodiedbench.planner.planner_config.generation_guide import vlm_generation_guide, llm_generation_guide
from embodiedbench.planner.planner_utils import template
t = json.loads(sys.argv[1])
lang = t.get("language_only", False)
request = "language only" if lang else "with the image"
folder = os.path.dirname(prompts.__file__)
name = {"alfred": "alfred_long_horizon_examples.json" if t["subset"] == "long_horizon" else "alfred_examples.json",
        "habitat": "habitat_examples.json"}[t["suite"]]
examples = json.load(open(os.path.join(folder, name)))[: t["n_shots"]]
system = getattr(prompts, t["suite"] + "_system_prompt")
actions = t["actions"]
last = len(actions) - 1
listing = ", ".join("\naction id %d: %s" % (i, a) for i, a in enumerate(actions))
instruction = t["instruction"].rstrip(".")
rewrites = t["client"] in ("qwen2-vl-72b", "llama-3.2-90b", "internvl")
label = "image/png" if t["client"] in ("gpt", "local") else "image/jpeg"
def head(spacing):
    shown = "\n\n".join("## FAKE example heading%s%d: \n %s" % (spacing, i, x) for i, x in enumerate(examples))
    return system.format(last, listing, shown)
def prompt(history):
    if not history:
        text = head(" ") + "\n\n## FAKE instruction line: %s." % instruction
        text += " FAKE first-turn request, %s (0 ~ %d)." % (request, last)
    else:
        if t.get("chat_history"):
            text = "FAKE short instruction line: %s." % instruction
        else:
            text = head("  ") + "\n\n## FAKE instruction line: %s." % instruction
        text += "\n\n FAKE history heading:"
        for i, (action, feedback) in enumerate(history):
            text += "\nFAKE step %d, id %d, %s, feedback: %s" % (i, action, actions[action], feedback)
        text += "\n\n FAKE re-plan request, %s, for '%s', FAKE feedback clause (0 ~ %d)." % (
            "language only" if lang else "with the image", instruction, last)
    if t["client"] in ("qwen2-vl-72b", "internvl"):
        text += template
    return text
messages, out = [], []
for turn in t["turns"]:
    text = {"type": "text", "text": prompt(turn["history"])}
    if lang:
        content = [text]
    elif t.get("multistep"):
        shown = min(t["multistep"], len(turn["history"]) + 1)
        content = [text] + [{"type": "image_url", "image_url": {"url": label}}] * shown
    else:
        content = [{"type": "image_url", "image_url": {"url": label}}, text]
    user = {"role": "user", "content": content}
    sent = messages + [user] if t.get("chat_history") else [user]
    out.append({"messages": sent, "response_format": {"type": "json_schema", "json_schema": {
        "name": "embodied_planning", "schema": llm_generation_guide if lang else vlm_generation_guide}},
        "temperature": 0.0, "max_tokens": 2048})
    reply = turn["reply"]
    if rewrites:
        reply = reply.replace("'", '"').replace('"s ', "'s ").replace("```json", "").replace("```", "")
    messages = sent + [{"role": "assistant", "content": [{"type": "text", "text": reply}]}]
print(json.dumps(out))
"###;

/// `body`'s fields that the planner decides, every image cut to its label (its bytes checked to be a PNG at
/// EmbodiedBench's resolution, whatever the label), and the shade of each image (the fake's frames are one
/// colour).
fn labelled(body: &Value) -> (Value, Vec<u8>) {
    use base64::Engine;
    let mut shades = Vec::new();
    let mut body = body.clone();
    for message in body["messages"].as_array_mut().unwrap() {
        let Some(parts) = message["content"].as_array_mut() else { continue };
        for part in parts {
            let Some(url) = part["image_url"]["url"].as_str().map(str::to_string) else { continue };
            let (label, data) = url.split_once(";base64,").unwrap();
            let bytes = base64::engine::general_purpose::STANDARD.decode(data).unwrap();
            let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
            assert_eq!((reader.info().width, reader.info().height), (500, 500), "at EmbodiedBench's resolution");
            let mut pixels = vec![0; reader.output_buffer_size()];
            reader.next_frame(&mut pixels).unwrap();
            shades.push(pixels[0]);
            part["image_url"]["url"] = json!(label.trim_start_matches("data:"));
        }
    }
    for absent in ["top_p", "top_k", "chat_template_kwargs", "tools"] {
        assert!(body.get(absent).is_none(), "EmbodiedBench's client sends no {absent}: {}", body[absent]);
    }
    let fields = json!({
        "messages": body["messages"],
        "response_format": body["response_format"],
        // Python writes its 0 as `0`, serde as `0.0`: the same JSON number.
        "temperature": body["temperature"].as_f64(),
        "max_tokens": body["max_tokens"],
    });
    (fields, shades)
}

/// The requests of `spec`'s turns as EmbodiedBench would send them ([`PLANNER_CONVERSATION`]).
fn planner_requests(data: &Path, spec: &Value) -> Vec<Value> {
    let out = fake_eb_python(data).args(["-c", PLANNER_CONVERSATION]).arg(spec.to_string()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// A name list of the fake package, as JSON (`module`'s `name`).
fn fake_list(data: &Path, module: &str, name: &str) -> Vec<String> {
    let code = format!("import json; from {module} import {name}; print(json.dumps({name}))");
    let out = fake_eb_python(data).args(["-c", &code]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn embodiedbench_protocol_keeps_its_chat_history_multistep_frames_and_language_only_text() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path();
    std::fs::create_dir_all(data.join("eb_alfred")).unwrap();
    let alfred = json!({"base": [{"task": "t/trial_T0", "repeat_idx": 0, "instruction": "Open the fridge.",
        "fake_plan": ["find a Apple", "pick up the Apple", "find a Fridge", "open the Fridge"]}]});
    std::fs::write(data.join("eb_alfred/splits.json"), alfred.to_string()).unwrap();
    let pack = import_suite(data, &alfred, "alfred");
    let actions = fake_list(data, "embodiedbench.envs.eb_alfred.EBAlfEnv", "GLOBAL_SKILLS");
    let first = plan(&[(FIND_APPLE, "find a Apple"), (OPEN_FRIDGE, "open the Fridge")]);
    let second =
        plan(&[(PICK_APPLE, "pick up the Apple"), (FIND_FRIDGE, "find a Fridge"), (OPEN_FRIDGE, "open the Fridge")]);
    let history = json!([
        [FIND_APPLE, "Last action executed successfully."],
        [OPEN_FRIDGE, "Last action is invalid. The fake cannot open the Fridge now."]
    ]);
    let turns =
        json!([{"history": [], "reply": first_text(&first)}, {"history": history, "reply": first_text(&second)}]);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    for (model, args, client, chat_history, multistep, language_only) in [
        ("Qwen/Qwen2-VL-72B-Instruct", r#"{"chat_history": true}"#, "qwen2-vl-72b", true, 0, false),
        ("gpt-4o", r#"{"multistep": 2}"#, "gpt", false, 2, false),
        ("gpt-4o", r#"{"language_only": true}"#, "gpt", false, 0, true),
    ] {
        let replies = BTreeMap::from([("eb-alfred-base-0000".to_string(), vec![first.clone(), second.clone()])]);
        let server = runtime
            .block_on(FakeModelServer::start(FakeMode::PerEpisode { replies }, Faults::default(), 0, true))
            .unwrap();
        let run = data.join(format!("run-{client}-{multistep}-{language_only}"));
        let out = praxis_with_fake_eb(data)
            .arg("run")
            .arg(&pack)
            .args(["--env", "py:praxis_sims.embodiedbench:EBAlfred", "--protocol", "embodiedbench"])
            .args(["--protocol-args", args, "--model-url", &server.base_url(), "--model", model, "--out"])
            .arg(&run)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert_eq!(results(&run)[0]["w"], true);
        let spec = json!({"suite": "alfred", "subset": "base", "actions": actions, "instruction": "Open the fridge.",
            "n_shots": 10, "client": client, "chat_history": chat_history, "multistep": multistep, "turns": turns,
            "language_only": language_only});
        let expected = planner_requests(data, &spec);
        let sent: Vec<(Value, Vec<u8>)> = server.recorded().iter().map(|r| labelled(&r.body)).collect();
        assert_eq!(sent.len(), 2, "{client}");
        for (turn, ((got, _), want)) in sent.iter().zip(&expected).enumerate() {
            assert_eq!(got, want, "{client}, turn {}", turn + 1);
        }
        if multistep > 0 {
            // The frames after the last two steps, oldest first: the fake's shades 40 and 80 a step, 7 an episode.
            assert_eq!(sent[1].1, [47, 87], "the frames of steps 1 and 2");
        }
    }
}

/// `praxis check-env PACK --env py:praxis_sims.embodiedbench:CLASS` over the fake's `data`: its report, and whether
/// it passed.
fn check_env_of(data: &Path, pack: &Path, class: &str) -> (String, bool) {
    let env = format!("py:praxis_sims.embodiedbench:{class}");
    let out = praxis_with_fake_eb(data).arg("check-env").arg(pack).args(["--env", &env]).output().unwrap();
    (format!("{}{}", String::from_utf8_lossy(&out.stdout), crate::support::text(&out)), out.status.success())
}

/// The adapter passes the env contract's check on both suites (over the fake package): determinism, resets,
/// hostile actions refused as invalid, a skill past the list refused, the first skill taken.
#[test]
fn the_adapter_passes_check_env_on_both_suites() {
    let dir = tempfile::tempdir().unwrap();
    let pack = alfred_pack(dir.path());
    let (said, passed) = check_env_of(dir.path(), &pack, "EBAlfred");
    assert!(passed && said.contains("2 of 2 episodes conform"), "{said}");
    assert!(said.contains("eb-alfred-base-0000: conforms") && said.contains("2 skills"), "{said}");

    let data = dir.path().join("habitat");
    std::fs::create_dir_all(&data).unwrap();
    habitat_dataset(&data);
    let splits = data.join("exported.json");
    export_habitat(&data, "base", &splits);
    let (said, passed) = check_env_of(&data, &import_habitat(&data, &splits, "exported"), "EBHabitat");
    assert!(passed && said.contains("episodes conform"), "{said}");
}

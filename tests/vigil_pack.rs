//! `praxis pack import-vigil` over a VIGIL-shaped checkout made here from VIGIL's documented layout
//! (`vigil/data/paths.py`: `data/benchmark/packs/`, `data/episodes/<id>/episode.json`, `data/scenes/<ref>/house.json`;
//! `vigil/data/episodes.py`: the pack's rows and the episode file's fields; `vigil/envs/thor.py`: a ProcTHOR
//! episode's house). No VIGIL file is copied: the episodes are built here.

use std::path::Path;

use praxis_episodes::External;
use serde_json::{Value, json};

use crate::support::{praxis, text};

fn write(path: &Path, v: &Value) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

/// A VIGIL-style episode file of family `family` in `scene`.
fn episode(id: &str, family: &str, template: &str, scene: Value, budget: (u32, u32)) -> Value {
    json!({
        "episode_id": id,
        "scene": scene,
        "agent_init": {"position": {"x": 0.0, "y": 0.9, "z": 0.0}, "rotation": {"x": 0, "y": 90, "z": 0}, "horizon": 0},
        "task": {"instruction": format!("Do the {template} task."), "task_family": family,
                 "functional_template": template, "difficulty": "easy", "primary_capabilities": ["PG"]},
        "budget": {"max_steps": budget.0, "max_invalid_actions": budget.1},
        "interactables": [],
        "success_condition": {"type": "target_grounded", "target_object_type": "Fridge"},
    })
}

/// A checkout with three episodes, the pack listing them out of id order: an iTHOR PG, a ProcTHOR SV with its
/// house, an iTHOR DA.
fn checkout(root: &Path) {
    let data = root.join("data");
    let ithor = json!({"platform": "ithor", "scene_id": "FloorPlan1"});
    let procthor = json!({"platform": "procthor", "scene_id": "Procedural"});
    write(
        &data.join("episodes/pg_b/episode.json"),
        &episode("pg_b", "S1_pixel_grounding", "visible_ground", ithor.clone(), (5, 3)),
    );
    let mut sv = episode("sv_a", "S4_state_recognition", "verify_open_state", procthor, (5, 2));
    sv["scene_ref"] = json!("procthor_seed1");
    write(&data.join("episodes/sv_a/episode.json"), &sv);
    write(&data.join("scenes/procthor_seed1/house.json"), &json!({"rooms": [], "objects": []}));
    write(
        &data.join("episodes/da_c/episode.json"),
        &episode("da_c", "S2_distance_approach", "approach_then_report", ithor, (12, 4)),
    );
    let row = |id: &str, family: &str, group: &str| json!({"episode_id": id, "task_family": family, "scene_id": "x", "target_group": group});
    write(
        &data.join("benchmark/packs/mixed_mainline_manual_revised_1000_v2.json"),
        &json!({"pack_id": "test_pack", "episodes": [
            row("pg_b", "S1_pixel_grounding", ""), row("sv_a", "S4_state_recognition", "container_access"),
            row("da_c", "S2_distance_approach", "")]}),
    );
}

fn sha256(path: &Path) -> String {
    praxis_episodes::pack::sha256_hex(&std::fs::read(path).unwrap())
}

/// The pack holds VIGIL's ids in VIGIL's order with each file's hash; a family filter keeps its own; a missing
/// episode file, a missing house and a changed file are each refused naming the file.
#[test]
fn vigils_episodes_import_in_its_order_with_their_hashes_and_a_changed_install_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("VIGIL");
    checkout(&root);
    let pack = dir.path().join("vigil-ai2thor.jsonl");
    let out = praxis().args(["pack", "import-vigil"]).arg(&root).arg("--out").arg(&pack).output().unwrap();
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("wrote 3 of VIGIL's episodes (1 with a ProcTHOR house)"), "{}", text(&out));
    let loaded = praxis_episodes::read_pack(&pack).unwrap();
    let ids: Vec<&str> = loaded.episodes.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids, ["pg_b", "sv_a", "da_c"], "VIGIL's pack order");
    let codes: Vec<&str> = loaded.episodes.iter().map(|e| e.family.code()).collect();
    assert_eq!(codes, ["PG", "SV", "DA"]);
    let data = root.join("data").canonicalize().unwrap();
    for e in &loaded.episodes {
        let Some(External::Vigil(r)) = &e.external else { panic!("{} has no VIGIL reference", e.id) };
        assert_eq!((r.data_root.as_str(), r.pack_id.as_str()), (data.to_str().unwrap(), "test_pack"));
        assert_eq!(r.episode_sha256, sha256(&data.join(&r.episode_file)));
        assert_eq!(e.interface.as_str(), "vigil");
        let facts = e.benchmark.as_ref().unwrap();
        assert_eq!(facts["success_condition"]["type"], "target_grounded");
    }
    let sv = &loaded.episodes[1];
    let Some(External::Vigil(r)) = &sv.external else { unreachable!() };
    assert_eq!(r.house_file.as_deref(), Some("scenes/procthor_seed1/house.json"));
    assert_eq!(r.house_sha256.as_deref(), Some(sha256(&data.join("scenes/procthor_seed1/house.json")).as_str()));
    assert_eq!((sv.max_steps, sv.max_invalid), (5, Some(2)), "the episode's own budget");
    assert_eq!(sv.benchmark.as_ref().unwrap()["target_group"], "container_access", "the pack row's bucket");
    let validated = praxis().args(["pack", "validate"]).arg(&pack).output().unwrap();
    assert!(validated.status.success(), "{}", text(&validated));

    let only = dir.path().join("sv.jsonl");
    let out = praxis()
        .args(["pack", "import-vigil"])
        .arg(&root)
        .args(["--families", "SV", "--out"])
        .arg(&only)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(praxis_episodes::read_pack(&only).unwrap().episodes.len(), 1);

    // A run on an install whose file changed since the import is refused, naming the file, before anything runs.
    let sv_file = data.join("episodes/sv_a/episode.json");
    let original = std::fs::read(&sv_file).unwrap();
    std::fs::write(
        &sv_file,
        String::from_utf8(original.clone()).unwrap().replace("verify_open_state", "verify_toggled"),
    )
    .unwrap();
    let run = praxis()
        .arg("run")
        .arg(&pack)
        .args(["--policy", "random", "--out"])
        .arg(dir.path().join("run"))
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(
        text(&run).contains(&format!("episode sv_a: {} changed since the pack was imported", sv_file.display())),
        "{}",
        text(&run)
    );
    std::fs::write(&sv_file, &original).unwrap();

    // A missing house and a missing episode file are refused at import, naming the file.
    let house = data.join("scenes/procthor_seed1/house.json");
    std::fs::remove_file(&house).unwrap();
    let out = praxis()
        .args(["pack", "import-vigil"])
        .arg(&root)
        .arg("--out")
        .arg(dir.path().join("x.jsonl"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        text(&out).contains("episodes/sv_a/episode.json: a ProcTHOR episode whose house is in none of"),
        "{}",
        text(&out)
    );
    assert!(text(&out).contains("procthor_seed1"), "{}", text(&out));
    let run = praxis()
        .arg("run")
        .arg(&pack)
        .args(["--policy", "random", "--out"])
        .arg(dir.path().join("run2"))
        .output()
        .unwrap();
    assert!(text(&run).contains("house.json is missing since the pack was imported"), "{}", text(&run));
    write(&house, &json!({"rooms": [], "objects": []}));
    std::fs::remove_file(data.join("episodes/da_c/episode.json")).unwrap();
    let out = praxis()
        .args(["pack", "import-vigil"])
        .arg(&root)
        .arg("--out")
        .arg(dir.path().join("y.jsonl"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(text(&out).contains("episodes/da_c/episode.json: missing: pack"), "{}", text(&out));
    let out = praxis()
        .args(["pack", "import-vigil"])
        .arg(dir.path())
        .arg("--out")
        .arg(dir.path().join("z.jsonl"))
        .output()
        .unwrap();
    assert!(text(&out).contains("no VIGIL data here"), "{}", text(&out));
}

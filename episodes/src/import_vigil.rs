//! `praxis pack import-vigil`: VIGIL's own episodes as a frozen praxis pack of references ([`VigilEpisode`]), in
//! VIGIL's pack order, validated as VIGIL's runner would find them (`vigil/data/episodes.py`'s `load_pack` and
//! `EpisodeSpec`, `vigil/data/paths.py`'s `resolve_episode_path`, `vigil/envs/thor.py`'s ProcTHOR house lookup):
//! every pack entry names an id, ids are unique single directory names, each has its `episodes/<id>/episode.json`,
//! which reads as VIGIL reads it, and each ProcTHOR episode's scene reference has its house. The pack keeps the
//! SHA-256 of every file an episode runs from; [`check_install`] refuses a checkout whose files changed.
//!
//! What praxis's rules read of an episode (its success condition, template, difficulty, capabilities,
//! interactables, target group) goes into the episode's `benchmark` facts, so praxis's port of VIGIL's judge can
//! settle it beside VIGIL's own.

use std::path::{Path, PathBuf};

use praxis_envs::{ExpectedReport, Predicate, ReportStatus};
use serde_json::{Map, Value, json};

use crate::external::{External, VigilEpisode};
use crate::pack::{Episode, Family, Interface, sha256_hex};

/// The pack VIGIL's runner takes by default (`vigil/data/paths.py`'s `CANONICAL_PACK`).
pub const CANONICAL_PACK: &str = "benchmark/packs/mixed_mainline_manual_revised_1000_v2.json";

/// The interface VIGIL's episodes are asked in.
pub const VIGIL: Interface = Interface::known("vigil");

/// Why VIGIL's episodes cannot be imported or run from an install: each names the file and the fix.
#[derive(Debug, thiserror::Error)]
pub enum VigilImportError {
    /// No VIGIL data directory where one was given.
    #[error(
        "{root}: no VIGIL data here (neither {root}/data/{CANONICAL_PACK} nor {root}/{CANONICAL_PACK})\nfix: give \
         the root of a VIGIL checkout, or its data directory, or name the pack file"
    )]
    NoData {
        /// What was given.
        root: String,
    },
    /// A file cannot be read or is not what VIGIL reads.
    #[error("{file}: {reason}")]
    File {
        /// The file.
        file: String,
        /// What is wrong, and the fix.
        reason: String,
    },
    /// A pack entry cannot be used.
    #[error("{pack}: episodes[{index}]: {reason}")]
    Entry {
        /// The pack file.
        pack: String,
        /// The entry's position.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// An install's file is not the one the pack was imported from.
    #[error(
        "episode {episode}: {file} {what} since the pack was imported\nfix: run on the VIGIL checkout the pack was \
         imported from, or import the pack again (praxis pack import-vigil)"
    )]
    Changed {
        /// The episode.
        episode: String,
        /// The file.
        file: String,
        /// `changed` or `is missing`.
        what: &'static str,
    },
    /// The family filter names no family of VIGIL's.
    #[error("no VIGIL family {family:?}: use {known}")]
    UnknownFamily {
        /// What was given.
        family: String,
        /// VIGIL's codes.
        known: String,
    },
}

/// VIGIL's data directory under `root`: `root/data` for a checkout, else `root` itself.
pub fn data_root(root: &Path) -> Result<PathBuf, VigilImportError> {
    [root.join("data"), root.to_path_buf()]
        .into_iter()
        .find(|d| d.join(CANONICAL_PACK).is_file() || d.join("episodes").is_dir())
        .ok_or_else(|| VigilImportError::NoData { root: root.display().to_string() })
}

fn read_object(path: &Path) -> Result<(Map<String, Value>, Vec<u8>), VigilImportError> {
    let file = || path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| VigilImportError::File { file: file(), reason: e.to_string() })?;
    match serde_json::from_slice::<Value>(&bytes) {
        Ok(Value::Object(map)) => Ok((map, bytes)),
        Ok(_) => Err(VigilImportError::File { file: file(), reason: "not a JSON object, which VIGIL expects".into() }),
        Err(e) => Err(VigilImportError::File { file: file(), reason: format!("not JSON: {e}") }),
    }
}

fn text<'a>(map: &'a Map<String, Value>, key: &str) -> Option<&'a str> {
    map.get(key).and_then(Value::as_str).map(str::trim).filter(|s| !s.is_empty())
}

/// A VIGIL pack: its id, and each entry's episode id with its row, in the pack's order.
struct VigilPack {
    id: String,
    rows: Vec<(String, Map<String, Value>)>,
}

/// The ids of VIGIL's pack at `pack`, in its order (`load_pack`: a path entry is read for its id, a row gives it).
fn pack_ids(pack: &Path) -> Result<VigilPack, VigilImportError> {
    let (payload, _) = read_object(pack)?;
    let shown = pack.display().to_string();
    let Some(Value::Array(entries)) = payload.get("episodes") else {
        return Err(VigilImportError::File { file: shown, reason: "must contain an 'episodes' list".into() });
    };
    if entries.is_empty() {
        return Err(VigilImportError::File { file: shown, reason: "contains no episodes".into() });
    }
    let pack_id = text(&payload, "pack_id")
        .map(str::to_string)
        .unwrap_or_else(|| pack.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default());
    let base = pack.parent().unwrap_or(Path::new("."));
    let mut ids: Vec<(String, Map<String, Value>)> = Vec::new();
    for (index, entry) in entries.iter().enumerate() {
        let bad = |reason: String| VigilImportError::Entry { pack: shown.clone(), index, reason };
        let row = match entry {
            Value::String(path) => read_object(&base.join(path))?.0,
            Value::Object(o) => match o.get("path").and_then(Value::as_str) {
                Some(path) => read_object(&base.join(path))?.0,
                None => o.clone(),
            },
            _ => return Err(bad("must be an object or a path string".into())),
        };
        let Some(id) = text(&row, "episode_id").map(str::to_string) else {
            return Err(bad("has no episode_id".into()));
        };
        // `resolve_episode_path(..., allow_path=False)`: an id is one directory name.
        if id == "." || id == ".." || id.contains('/') || id.contains('\\') {
            return Err(bad(format!("episode id {id:?} is not a single directory name")));
        }
        if ids.iter().any(|(seen, _)| *seen == id) {
            return Err(bad(format!("duplicate episode_id {id}")));
        }
        ids.push((id, row));
    }
    Ok(VigilPack { id: pack_id, rows: ids })
}

/// A ProcTHOR episode's house file (`PublicThorEnv._load_procthor_house`): `None` for an iTHOR episode or a house
/// given inline; an error naming the references searched when there is none.
fn house_file(data: &Path, spec: &Map<String, Value>, file: &str) -> Result<Option<PathBuf>, VigilImportError> {
    let scene = spec.get("scene").and_then(Value::as_object).cloned().unwrap_or_default();
    let platform = text(&scene, "platform").unwrap_or("ithor").to_lowercase();
    if platform != "procthor" || scene.get("house").is_some_and(Value::is_object) {
        return Ok(None);
    }
    if scene.get("house_json").is_some_and(Value::is_object) {
        return Ok(None);
    }
    let scene_id = text(&scene, "scene_id").filter(|s| *s != "Procedural");
    let refs: Vec<&str> = [
        text(spec, "scene_ref").or_else(|| text(&scene, "scene_ref")).or(scene_id),
        text(&scene, "scene_ref"),
        scene_id,
    ]
    .into_iter()
    .flatten()
    .collect();
    for r in &refs {
        let dir = data.join("scenes").join(r);
        if dir.join("house.json").is_file() {
            return Ok(Some(dir.join("house.json")));
        }
        if let Ok((catalog, _)) = read_object(&dir.join("scene.json"))
            && let Some(house) = text(&catalog, "house_path")
            && dir.join(house).is_file()
        {
            return Ok(Some(dir.join(house)));
        }
    }
    Err(VigilImportError::File {
        file: file.to_string(),
        reason: format!(
            "a ProcTHOR episode whose house is in none of {} (scene_ref {})",
            data.join("scenes").display(),
            if refs.is_empty() { "<none>".to_string() } else { refs.join(", ") }
        ),
    })
}

/// VIGIL's episodes of the pack at `pack` (VIGIL's canonical pack under `root` when `None`), of `families` only when
/// given, as praxis episodes referring to the checkout, in the pack's order.
pub fn import_vigil(
    root: &Path,
    pack: Option<&Path>,
    families: Option<&[Family]>,
) -> Result<Vec<Episode>, VigilImportError> {
    let data = data_root(root)?;
    let data = data.canonicalize().unwrap_or(data);
    let pack = pack.map_or_else(|| data.join(CANONICAL_PACK), Path::to_path_buf);
    let VigilPack { id: pack_id, rows } = pack_ids(&pack)?;
    let mut out = Vec::new();
    for (id, row) in rows {
        let relative = format!("episodes/{id}/episode.json");
        let path = data.join(&relative);
        if !path.is_file() {
            return Err(VigilImportError::File {
                file: path.display().to_string(),
                reason: format!("missing: pack {} names episode {id}, which has no episode file", pack.display()),
            });
        }
        let (spec, bytes) = read_object(&path)?;
        let episode = episode_of(&id, &row, &spec, &relative, &bytes, &data, &pack_id)?;
        if families.is_none_or(|f| f.contains(&episode.family)) {
            out.push(episode);
        }
    }
    Ok(out)
}

/// One episode from its pack row and its episode file (`EpisodeSpec.from_dict`, either style).
fn episode_of(
    id: &str,
    row: &Map<String, Value>,
    spec: &Map<String, Value>,
    relative: &str,
    bytes: &[u8],
    data: &Path,
    pack_id: &str,
) -> Result<Episode, VigilImportError> {
    let file = data.join(relative).display().to_string();
    let bad = |reason: String| VigilImportError::File { file: file.clone(), reason };
    let obj = |m: &Map<String, Value>, k: &str| m.get(k).and_then(Value::as_object).cloned().unwrap_or_default();
    let vigil_style = ["scene", "task", "budget"].iter().any(|k| spec.contains_key(*k));
    let (task, budget) = (obj(spec, "task"), obj(spec, "budget"));
    if vigil_style {
        let missing: Vec<&str> = ["episode_id", "scene", "agent_init", "task", "budget", "success_condition"]
            .into_iter()
            .filter(|k| !spec.contains_key(*k))
            .collect();
        if !missing.is_empty() {
            return Err(bad(format!("VIGIL-style episode config is missing required fields: {}", missing.join(", "))));
        }
        let scene = obj(spec, "scene");
        let controller = obj(&scene, "controller");
        if text(&scene, "scene_id").or_else(|| text(&controller, "scene")).is_none() {
            return Err(bad("VIGIL-style episode scene must define scene_id or controller.scene".into()));
        }
    } else {
        let missing: Vec<&str> =
            ["episode_id", "scene_id", "task_family"].into_iter().filter(|k| text(spec, k).is_none()).collect();
        if !missing.is_empty() {
            return Err(bad(format!("episode manifest row is missing required fields: {}", missing.join(", "))));
        }
    }
    if text(spec, "episode_id") != Some(id) {
        return Err(bad(format!(
            "its episode_id is {:?}, and it is the file of {id:?}: VIGIL's traces would carry the other id",
            text(spec, "episode_id").unwrap_or("")
        )));
    }
    let hints = obj(spec, "trace_hints");
    let pick = |k: &str| -> Option<Value> {
        [&task, spec, &hints, row].iter().find_map(|m| m.get(k).filter(|v| !v.is_null()).cloned())
    };
    let task_family = [&task, &hints, spec, row].iter().find_map(|m| text(m, "task_family")).unwrap_or("unknown");
    let family = praxis_vigil::verdict::family_code(task_family)
        .map(Family::known)
        .ok_or_else(|| bad(format!("task_family {task_family:?} is none of VIGIL's eight families")))?;
    let max_steps = budget.get("max_steps").or_else(|| spec.get("max_steps")).and_then(Value::as_u64).unwrap_or(0);
    if max_steps == 0 || max_steps > u64::from(u32::MAX) {
        return Err(bad("budget.max_steps must be a positive integer".into()));
    }
    let max_invalid = budget.get("max_invalid_actions").and_then(Value::as_u64).unwrap_or(0).min(u64::from(u32::MAX));
    let instruction = [&task, spec]
        .iter()
        .find_map(|m| text(m, "instruction").or_else(|| text(m, "task_instruction")))
        .unwrap_or("")
        .to_string();
    let condition = spec.get("success_condition").or_else(|| spec.get("success_spec")).cloned().unwrap_or(Value::Null);
    let interactables = spec.get("interactables").cloned().unwrap_or_else(|| json!([]));
    let mut facts = json!({
        "success_condition": condition,
        "functional_template": pick("functional_template").unwrap_or(Value::Null),
        "difficulty": pick("difficulty").or_else(|| pick("aux_difficulty")).unwrap_or(Value::Null),
        "primary_capabilities": pick("primary_capabilities").unwrap_or_else(|| json!([])),
        "interactables": interactables,
        "target_group": pick("target_group").unwrap_or(Value::Null),
        "task_family": task_family,
    });
    if let Some(intent) = pick("intent") {
        facts["intent"] = intent;
    }
    let house = house_file(data, spec, &file)?;
    let (house_file, house_sha256) = match &house {
        Some(path) => {
            let bytes = std::fs::read(path)
                .map_err(|e| VigilImportError::File { file: path.display().to_string(), reason: e.to_string() })?;
            let relative = path.strip_prefix(data).unwrap_or(path).display().to_string();
            (Some(relative), Some(sha256_hex(&bytes)))
        }
        None => (None, None),
    };
    Ok(Episode {
        id: id.to_string(),
        family,
        instruction,
        feasible: true,
        goal: Some(Predicate::TaskSuccess),
        expected_report: ExpectedReport { status: ReportStatus::Success, answer: None },
        interface: VIGIL,
        skill_set: Default::default(),
        max_steps: max_steps as u32,
        max_invalid: Some(max_invalid as u32),
        oracle_steps: 0,
        tags: Vec::new(),
        scene: praxis_house::Scene::empty(),
        external: Some(External::Vigil(VigilEpisode {
            data_root: data.display().to_string(),
            pack_id: pack_id.to_string(),
            episode_file: relative.to_string(),
            episode_sha256: sha256_hex(bytes),
            house_file,
            house_sha256,
        })),
        benchmark: Some(facts),
    })
}

/// Every file `episode` runs from is in the install at `data_root` (the pack's own when `None`) with the bytes the
/// pack was imported from. Nothing to check for an episode that is not VIGIL's.
pub fn check_install(episode: &Episode, data_root: Option<&Path>) -> Result<(), VigilImportError> {
    let Some(External::Vigil(r)) = &episode.external else { return Ok(()) };
    let root = data_root.map_or_else(|| PathBuf::from(&r.data_root), Path::to_path_buf);
    let files = std::iter::once((&r.episode_file, Some(&r.episode_sha256)))
        .chain(r.house_file.as_ref().map(|f| (f, r.house_sha256.as_ref())));
    for (file, sha) in files {
        let path = root.join(file);
        let changed =
            |what| VigilImportError::Changed { episode: episode.id.clone(), file: path.display().to_string(), what };
        let bytes = std::fs::read(&path).map_err(|_| changed("is missing"))?;
        if sha.is_some_and(|s| *s != sha256_hex(&bytes)) {
            return Err(changed("changed"));
        }
    }
    Ok(())
}

/// What is wrong with an external episode that is VIGIL's (empty when nothing).
pub fn check_external(e: &Episode, external: &External) -> Vec<String> {
    let mut out = Vec::new();
    let External::Vigil(r) = external else { return out };
    if e.interface != VIGIL {
        out.push("a VIGIL episode acts through VIGIL's interface: set \"interface\": \"vigil\"".into());
    }
    if e.goal != Some(Predicate::TaskSuccess) {
        out.push("a VIGIL episode's goal is VIGIL's own verdict: set \"goal\": \"task_success\"".into());
    }
    if !e.scene.is_empty() {
        out.push("a VIGIL episode has no house scene: leave \"scene\" out".into());
    }
    if r.episode_sha256.len() != 64 || r.house_file.is_some() != r.house_sha256.is_some() {
        out.push(
            "external.vigil: each file needs its sha256 (import the pack again with praxis pack import-vigil)".into(),
        );
    }
    out
}

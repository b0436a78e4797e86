//! Reading a run directory's files, for the commands that look at a run (`compare`, `summary`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use praxis_agent::results::EpisodeResult;
use praxis_agent::run_dir::read_results;

/// A run directory, or a results.jsonl in one, and its rows.
pub fn read_run(path: &Path) -> Result<(PathBuf, Vec<EpisodeResult>)> {
    let (dir, file) = if path.is_dir() {
        (path.to_path_buf(), path.join("results.jsonl"))
    } else {
        (path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf), path.to_path_buf())
    };
    if !file.exists() {
        bail!("{} not found: give a run directory or its results.jsonl", file.display());
    }
    let (rows, being_written) = read_results(&file)?;
    if let Some(line) = being_written {
        eprintln!("note: {}:{line}: a row still being written is left out", file.display());
    }
    Ok((dir, rows))
}

/// The run's pack hash: from manifest.json (a model run, also while unfinished) or summary.json (any finished run).
pub fn pack_sha256(dir: &Path) -> Result<Option<String>> {
    for (file, pointer) in [("manifest.json", "/pack_sha256"), ("summary.json", "/pack/sha256")] {
        if let Some(sha) = json_field(dir, file, pointer)?.as_ref().and_then(|v| v.as_str()) {
            return Ok(Some(sha.to_string()));
        }
    }
    Ok(None)
}

/// The run's fingerprint ([`praxis_agent::fingerprint`]): the one its manifest.json records, or derived from it for
/// runs from before praxis recorded one; `None` without a manifest.
pub fn fingerprint(dir: &Path) -> Result<Option<praxis_agent::fingerprint::Fingerprint>> {
    let path = dir.join("manifest.json");
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let manifest: praxis_agent::run_dir::RunManifest =
        serde_json::from_str(&text).with_context(|| format!("{}: not a run manifest", path.display()))?;
    if manifest.fingerprint.is_empty() {
        return Ok(Some(praxis_agent::fingerprint::fingerprint(&manifest)));
    }
    Ok(Some(manifest.fingerprint))
}

/// How many episodes the run is of, from manifest.json (model runs); `None` without one.
pub fn planned_episodes(dir: &Path) -> Result<Option<usize>> {
    Ok(json_field(dir, "manifest.json", "/episodes")?.as_ref().and_then(|e| e.as_array()).map(Vec::len))
}

/// The value at `pointer` in the JSON file `dir/file`; `None` when there is no such file or field.
fn json_field(dir: &Path, file: &str, pointer: &str) -> Result<Option<serde_json::Value>> {
    let path = dir.join(file);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut json: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    Ok(json.pointer_mut(pointer).map(serde_json::Value::take))
}

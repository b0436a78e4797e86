//! Reading a run directory's files, for the commands that look at a run (`compare`, `summary`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use praxis_agent::results::EpisodeResult;

/// A run directory, or a results.jsonl in one, and its rows.
pub fn read_run(path: &Path) -> Result<(PathBuf, Vec<EpisodeResult>)> {
    let (dir, file) = if path.is_dir() {
        (path.to_path_buf(), path.join("results.jsonl"))
    } else {
        (path.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf), path.to_path_buf())
    };
    let text = std::fs::read_to_string(&file)
        .with_context(|| format!("reading {}: give a run directory or its results.jsonl", file.display()))?;
    let mut rows = Vec::new();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    for (i, line) in lines.iter().enumerate() {
        match serde_json::from_str(line.trim_end()) {
            Ok(row) => rows.push(row),
            // A run still going (or killed) can end in a half-written row: it is not a finished episode yet.
            Err(_) if i + 1 == lines.len() && !line.ends_with('\n') => {
                eprintln!("note: {}:{}: a row still being written is left out", file.display(), i + 1);
            }
            Err(e) => bail!("{}:{}: not a results row: {e}", file.display(), i + 1),
        }
    }
    Ok((dir, rows))
}

/// The run's pack hash: from manifest.json (a model run, also while unfinished) or summary.json (any finished run).
pub fn pack_sha256(dir: &Path) -> Result<Option<String>> {
    for (file, pointer) in [("manifest.json", "/pack_sha256"), ("summary.json", "/pack/sha256")] {
        let path = dir.join(file);
        if !path.exists() {
            continue;
        }
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        let json: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        if let Some(sha) = json.pointer(pointer).and_then(|v| v.as_str()) {
            return Ok(Some(sha.to_string()));
        }
    }
    Ok(None)
}

/// How many episodes the run is of, from manifest.json (model runs); `None` without one.
pub fn planned_episodes(dir: &Path) -> Result<Option<usize>> {
    let path = dir.join("manifest.json");
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let json: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    Ok(json.get("episodes").and_then(|e| e.as_array()).map(Vec::len))
}

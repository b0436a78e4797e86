//! `praxis compare RUN_A RUN_B`: two runs of one pack, episode by episode.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use praxis_agent::compare::{compare, comparison_table, discordant_list};
use praxis_agent::results::EpisodeResult;

pub fn run(a: &Path, b: &Path, json: bool, episodes: bool) -> Result<ExitCode> {
    let (dir_a, rows_a) = read_run(a)?;
    let (dir_b, rows_b) = read_run(b)?;
    // Runs name their pack's hash (summary files from before praxis wrote it do not): then only the episodes'
    // family, feasibility and oracle steps, checked pair by pair, tell two packs apart.
    match (pack_sha256(&dir_a)?, pack_sha256(&dir_b)?) {
        (Some(ha), Some(hb)) if ha != hb => bail!(
            "the runs are of different packs: {} has pack sha256 {ha}, {} has {hb}; compare runs of one pack",
            dir_a.display(),
            dir_b.display()
        ),
        (Some(_), Some(_)) => {}
        _ => eprintln!("note: a run names no pack hash, so episodes are paired by id and checked field by field"),
    }
    let comparison =
        compare(&rows_a, &rows_b).with_context(|| format!("comparing {} with {}", dir_a.display(), dir_b.display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&comparison)?);
    } else {
        print!("{}", comparison_table(&comparison, &dir_a.display().to_string(), &dir_b.display().to_string()));
        if episodes {
            print!("\n{}", discordant_list(&comparison));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A run directory, or a results.jsonl in one, and its rows.
fn read_run(path: &Path) -> Result<(PathBuf, Vec<EpisodeResult>)> {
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
fn pack_sha256(dir: &Path) -> Result<Option<String>> {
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

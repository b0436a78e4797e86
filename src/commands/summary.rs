//! `praxis summary RUN_DIR`: a run's table from its results.jsonl, also while it runs or after it stopped.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use praxis_agent::interface::Interface;
use praxis_agent::score::{aggregate, summary_table};

use super::run_files::{fingerprint, planned_episodes, read_run};
use crate::cli::SummaryFormat;

pub fn run(path: &Path, format: SummaryFormat, out: Option<&Path>) -> Result<ExitCode> {
    let (dir, rows) = read_run(path)?;
    if format == SummaryFormat::Embodiedbench {
        let out = out.map_or_else(|| dir.join("embodiedbench"), Path::to_path_buf);
        super::summary_eb::write(&dir, &rows, &out)?;
        return Ok(ExitCode::SUCCESS);
    }
    if format == SummaryFormat::Vigil {
        let out = out.map_or_else(|| dir.join("vigil"), Path::to_path_buf);
        let recorded = |id: &str| {
            let path = praxis_episodes::file_in(&dir.join("episodes"), id, "mcap").ok()?;
            praxis_episodes::read_recording(&path).ok().map(|r| r.steps)
        };
        let files = praxis_agent::interface::Vigil.layout("vigil", &rows, &recorded).unwrap_or_default();
        let scored = files.iter().filter(|(path, _)| path.starts_with("scores/")).count();
        if scored == 0 {
            anyhow::bail!(
                "{}: no episode of this run was settled by VIGIL's rules (a run of a pack in VIGIL's interface is)\n\
                 fix: summarise a run of episodes/packs/vigil-house.jsonl or house-mini.jsonl",
                dir.display()
            );
        }
        for (path, text) in &files {
            let path = out.join(path);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
            }
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        }
        let traces = files.iter().filter(|(path, _)| path.starts_with("traces/")).count();
        println!(
            "wrote aggregate_score.json, {scored} score file(s) and {traces} trace(s) in VIGIL's layout to {}",
            out.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let of = planned_episodes(&dir)?.map_or_else(String::new, |n| format!(" of {n}"));
    let scored: Vec<_> = rows.iter().map(|r| r.scored()).collect();
    let measures = praxis_agent::interface::measures_of(rows.iter().map(|r| r.family));
    let mut table = summary_table(&aggregate(&scored), measures);
    for b in praxis_agent::interface::benchmark_summaries(&rows) {
        table.push_str(&format!("\n{}", b.table));
    }
    let header =
        fingerprint(&dir)?.map_or_else(String::new, |f| format!("\n{}\n", praxis_agent::fingerprint::one_line(&f)));
    println!("# {}: {} episode(s) finished{of}\n{header}\n{table}", dir.display(), rows.len());
    let errored = rows.iter().filter(|r| r.error.is_some()).count();
    if errored > 0 {
        eprintln!("{errored} episode(s) errored: rerun with --retry-errored --out {} to run them again", dir.display());
    }
    Ok(ExitCode::SUCCESS)
}

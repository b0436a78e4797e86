//! `praxis summary RUN_DIR`: a run's table from its results.jsonl, also while it runs or after it stopped.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;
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
    let of = planned_episodes(&dir)?.map_or_else(String::new, |n| format!(" of {n}"));
    let scored: Vec<_> = rows.iter().map(|r| r.scored()).collect();
    let measures = praxis_agent::interface::measures_of(rows.iter().map(|r| r.family));
    let table = summary_table(&aggregate(&scored), measures);
    let header =
        fingerprint(&dir)?.map_or_else(String::new, |f| format!("\n{}\n", praxis_agent::fingerprint::one_line(&f)));
    println!("# {}: {} episode(s) finished{of}\n{header}\n{table}", dir.display(), rows.len());
    let errored = rows.iter().filter(|r| r.error.is_some()).count();
    if errored > 0 {
        eprintln!("{errored} episode(s) errored: rerun with --retry-errored --out {} to run them again", dir.display());
    }
    Ok(ExitCode::SUCCESS)
}

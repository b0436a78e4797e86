//! `praxis summary RUN_DIR`: a run's table from its results.jsonl, also while it runs or after it stopped.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use praxis_agent::score::{aggregate, summary_table};

use super::run_files::{fingerprint, planned_episodes, read_run};

pub fn run(path: &Path, format: &str, out: Option<&Path>) -> Result<ExitCode> {
    let (dir, rows) = read_run(path)?;
    if format != "table" {
        let Some(benchmark) = praxis_agent::interface::ALL.iter().find(|i| i.layout_names().contains(&format)) else {
            let mut names = vec!["table"];
            names.extend(praxis_agent::interface::ALL.iter().flat_map(|i| i.layout_names()));
            anyhow::bail!("--format {format} is no layout praxis writes: use one of {}", names.join(", "));
        };
        let out = out.map_or_else(|| dir.join(format), Path::to_path_buf);
        let layout = benchmark
            .layout(format, &dir, &rows)
            .unwrap_or_else(|| Ok(Default::default()))
            .with_context(|| format!("{}: writing it in the {format} layout", dir.display()))?;
        for (file, bytes) in &layout.files {
            let path = out.join(file);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
            }
            std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))?;
        }
        for line in &layout.lines {
            println!("{line}");
        }
        println!("wrote {} file(s) under {}", layout.files.len(), out.display());
        for warning in &layout.warnings {
            eprintln!("{warning}");
        }
        return Ok(ExitCode::SUCCESS);
    }
    let of = planned_episodes(&dir)?.map_or_else(String::new, |n| format!(" of {n}"));
    let scored: Vec<_> = rows.iter().map(|r| r.scored()).collect();
    let measures = praxis_agent::interface::measures_of(rows.iter().map(|r| &r.family));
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

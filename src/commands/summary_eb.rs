//! `praxis summary --format embodiedbench`: a skill run's figures written as EmbodiedBench's evaluators write
//! theirs, per subset `SUBSET/results/episode_N_final_res.json` (N = index + 1, as its evaluators number them) and
//! `SUBSET/summary.json` (every key's mean over the subset's episodes).

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result, bail};
use praxis_agent::episode_loop::StepTrace;
use praxis_agent::results::EpisodeResult;
use praxis_agent::run_dir::UsageRow;
use praxis_agent::score::embodiedbench::{EbEpisodeRecord, eb_averages, eb_subset};
use praxis_episodes::external::EbSuite;

pub fn write(dir: &Path, rows: &[EpisodeResult], out: &Path) -> Result<()> {
    // The suite decides one subset's name (EB-ALFRED's `spatial`, EB-Habitat's `spatial_relationship`): the ids
    // of `pack import-eb` and of the EB-Habitat-like generator say which.
    let habitat = rows.iter().any(|r| r.id.starts_with("eb-habitat-") || r.id.starts_with("HAB-"));
    let suite = if habitat { EbSuite::Habitat } else { EbSuite::Alfred };
    let usage: BTreeMap<String, UsageRow> = praxis_agent::run_dir::read_usage(dir)?;
    let mut subsets: BTreeMap<&str, Vec<(u32, EbEpisodeRecord)>> = BTreeMap::new();
    let mut errored = 0;
    for (position, row) in rows.iter().enumerate() {
        let Some(subset) = eb_subset(suite, row.family) else {
            bail!(
                "{}: episode {} is of family {}, no EmbodiedBench subset: --format embodiedbench takes a skill \
                 suite's run",
                dir.display(),
                row.id,
                row.family.code()
            );
        };
        if row.error.is_some() {
            errored += 1;
            continue;
        }
        let trace_file = praxis_episodes::file_in(&dir.join("traces"), &row.id, "jsonl")
            .with_context(|| format!("episode id {:?}", row.id))?;
        let trace: Vec<StepTrace> =
            if trace_file.exists() { praxis_agent::run_dir::read_trace(&trace_file)? } else { Vec::new() };
        let index = row.id.rsplit('-').next().and_then(|n| n.parse::<u32>().ok()).unwrap_or(position as u32);
        subsets.entry(subset).or_default().push((index, EbEpisodeRecord::of(row, &trace, usage.get(&row.id))));
    }
    for (subset, records) in &subsets {
        let results = out.join(subset).join("results");
        std::fs::create_dir_all(&results).with_context(|| format!("creating {}", results.display()))?;
        for (index, record) in records {
            let file = results.join(format!("episode_{}_final_res.json", index + 1));
            std::fs::write(&file, serde_json::to_vec(record)?)
                .with_context(|| format!("writing {}", file.display()))?;
        }
        let only: Vec<EbEpisodeRecord> = records.iter().map(|(_, r)| r.clone()).collect();
        let a = eb_averages(&only);
        let file = out.join(subset).join("summary.json");
        std::fs::write(&file, serde_json::to_vec_pretty(&a)?).with_context(|| format!("writing {}", file.display()))?;
        println!(
            "{subset:<22} {:>3} episodes  task_success {:.3}  task_progress {:.3}  num_steps {:.2}",
            only.len(),
            a["task_success"],
            a["task_progress"],
            a["num_steps"]
        );
    }
    println!("wrote EB-{}'s layout under {}", suite.as_str(), out.display());
    if errored > 0 {
        eprintln!("{errored} errored episode(s) left out (EmbodiedBench's harness would have retried them)");
    }
    Ok(())
}

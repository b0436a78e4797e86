//! `praxis compare RUN_1 RUN_2`: two runs of one pack, episode by episode.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::ExitCode;

use super::run_files::{fingerprint, pack_sha256, read_run};
use anyhow::{Context, Result, bail};
use praxis_agent::results::EpisodeResult;
use praxis_agent::score::aggregate;
use praxis_agent::score::compare::{compare, comparison_table, discordant_list};
use praxis_report::summary_svg;

pub fn run(run_1: &Path, run_2: &Path, json: bool, episodes: bool, svg: Option<&Path>) -> Result<ExitCode> {
    let (dir_1, rows_1) = read_run(run_1)?;
    let (dir_2, rows_2) = read_run(run_2)?;
    // Runs name their pack's hash (summary files from before praxis wrote it do not): then only the episodes'
    // family, feasibility and oracle steps, checked pair by pair, tell two packs apart.
    match (pack_sha256(&dir_1)?, pack_sha256(&dir_2)?) {
        (Some(h1), Some(h2)) if h1 != h2 => bail!(
            "the runs are of different packs: {} has pack sha256 {h1}, {} has {h2}; compare runs of one pack",
            dir_1.display(),
            dir_2.display()
        ),
        (Some(_), Some(_)) => {}
        _ => eprintln!("note: a run names no pack hash, so episodes are paired by id and checked field by field"),
    }
    // What decides comparability first: a difference here can explain any difference below.
    if !json {
        match (fingerprint(&dir_1)?, fingerprint(&dir_2)?) {
            (Some(f1), Some(f2)) => {
                let differ = praxis_agent::fingerprint::differences(&f1, &f2);
                if differ.is_empty() {
                    println!("The runs' fingerprints are the same (protocol, prompt, images, decoding, server).\n");
                } else {
                    println!("The runs differ in what decides comparability:");
                    for line in &differ {
                        println!("  - {line}");
                    }
                    println!();
                }
            }
            _ => eprintln!("note: a run has no manifest.json, so its fingerprint is unknown"),
        }
    }
    let comparison =
        compare(&rows_1, &rows_2).with_context(|| format!("comparing {} with {}", dir_1.display(), dir_2.display()))?;
    let (name_1, name_2) = (dir_1.display().to_string(), dir_2.display().to_string());
    let measures = praxis_agent::interface::measures_of(rows_1.iter().chain(&rows_2).map(|r| &r.family));
    if json {
        println!("{}", serde_json::to_string_pretty(&comparison)?);
    } else {
        print!("{}", comparison_table(&comparison, measures, &name_1, &name_2));
        if episodes {
            print!("\n{}", discordant_list(&comparison));
        }
    }
    if let Some(path) = svg {
        // Both charts over the episodes both runs have, so the bars are of the same episodes.
        let both: BTreeSet<&str> = rows_1.iter().map(|r| r.id.as_str()).collect();
        let common = |rows: &[EpisodeResult]| -> Vec<_> {
            let ids_2: BTreeSet<&str> = rows_2.iter().map(|r| r.id.as_str()).collect();
            rows.iter()
                .filter(|r| both.contains(r.id.as_str()) && ids_2.contains(r.id.as_str()))
                .map(|r| r.scored())
                .collect()
        };
        let (s1, s2) = (aggregate(&common(&rows_1)), aggregate(&common(&rows_2)));
        let title = format!("run 1 = {name_1}, run 2 = {name_2}");
        std::fs::write(path, summary_svg(&title, &[("run 1", &s1), ("run 2", &s2)], measures))
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote the chart {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

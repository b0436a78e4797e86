//! `praxis compare RUN_A RUN_B`: two runs of one pack, episode by episode.

use std::path::Path;
use std::process::ExitCode;

use super::run_files::{pack_sha256, read_run};
use anyhow::{Context, Result, bail};
use praxis_agent::score::compare::{compare, comparison_table, discordant_list};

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

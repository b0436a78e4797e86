//! `praxis run`: a pack with a built-in policy, scored per family.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use praxis_agent::policy_run::{PolicyKind, run_policy_pack};
use praxis_agent::results::{PackId, write_run_files};
use praxis_agent::score::{aggregate, summary_table};

use crate::cli::{PolicyArg, RunArgs};

pub fn run(args: RunArgs) -> Result<ExitCode> {
    let Some(policy) = args.policy else {
        if args.model_url.is_some() || args.config.is_some() {
            return super::model_run::run(args);
        }
        bail!(
            "choose what acts: --policy oracle|random, or a model with --model-url URL --model NAME (or --config FILE)"
        );
    };
    let kind = match policy {
        PolicyArg::Oracle => PolicyKind::Oracle,
        PolicyArg::Random => PolicyKind::Random,
    };
    let pack = super::load_valid_pack(&args.pack)?;
    let mut episodes = pack.episodes.clone();
    if let Some(families) = &args.families {
        let keep = super::parse_families(families)?;
        episodes.retain(|e| keep.contains(&e.family));
    }
    let name = pack.manifest.name.clone();
    let out = args.out.unwrap_or_else(|| {
        let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
        PathBuf::from("runs").join(format!("{name}-{}-{secs}", kind.as_str()))
    });
    let workers = args.workers.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));

    let started = Instant::now();
    let envs = super::envs::factory(&args.env)?;
    let results = run_policy_pack(&name, &episodes, kind, &envs, workers);
    let elapsed = started.elapsed();
    let scored: Vec<_> = results.iter().map(|r| r.scored()).collect();
    let summary = aggregate(&scored);
    let header = format!(
        "# {name} ({} episodes, sha256 {}), policy {}, env {}",
        results.len(),
        pack.manifest.sha256,
        kind.as_str(),
        envs.name()
    );
    let pack_id = PackId { name: name.clone(), sha256: pack.manifest.sha256.clone() };
    write_run_files(&out, &results, &summary, &header, &pack_id)
        .with_context(|| format!("writing the run directory {}", out.display()))?;
    println!("{header}\n\n{}", summary_table(&summary));
    println!(
        "{} episodes in {:.2} s on {workers} thread(s); run directory {}",
        results.len(),
        elapsed.as_secs_f64(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

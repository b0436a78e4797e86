//! `praxis merge RUN_DIR`: the shards of a sharded run joined, and the run's summaries from all its episodes.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;
use praxis_agent::results::PackId;
use praxis_agent::shards::{ShardsError, merge};

use super::EXIT_RETRY;

pub fn run(root: &Path) -> Result<ExitCode> {
    let merged = match merge(root) {
        Ok(m) => m,
        Err(e @ ShardsError::Incomplete { .. }) => {
            // Worth retrying: run the missing shards (the message names them as sbatch --array= takes them).
            eprintln!(
                "error: {e}\nrun those shards again (praxis run ... --shard I/N --out {}), then merge",
                root.display()
            );
            return Ok(ExitCode::from(EXIT_RETRY));
        }
        Err(e) => return Err(e.into()),
    };
    let m = &merged.manifest;
    let header = format!(
        "# {} ({} episodes, sha256 {}), {}, env {}, merged from {} shards",
        m.pack,
        merged.results.len(),
        m.pack_sha256,
        m.actor.name(),
        m.env,
        merged.count
    );
    let pack = PackId { name: m.pack.clone(), sha256: m.pack_sha256.clone() };
    let extra = [("usage", serde_json::to_value(praxis_agent::runner::usage_summary(&merged.usage))?)];
    super::publish(root, &pack, &merged.results, &header, &extra)?;
    println!("merged {} episodes from {} shards into {}", merged.results.len(), merged.count, root.display());
    let errored = merged.results.iter().filter(|r| r.error.is_some()).count();
    if errored > 0 {
        eprintln!("{errored} episode(s) errored in every attempt: run their shards again, then merge");
        return Ok(ExitCode::from(EXIT_RETRY));
    }
    Ok(ExitCode::SUCCESS)
}

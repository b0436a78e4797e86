//! One module per subcommand.

mod bench;
mod check_env;
mod compare;
mod env_worker;
mod envs;
mod export;
mod import_vigil;
mod import_vigil_frames;
mod merge;
mod pack;
mod protocol;
mod render;
mod replay;
mod run;

pub use run::Retryable;
mod run_files;
mod serve;
mod serve_fake;
mod summary;

use std::process::ExitCode;

use anyhow::Result;
use praxis_episodes::Family;

use crate::cli::{Cli, Command};

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Pack { command } => pack::run(command),
        Command::Run(args) => run::run(*args),
        Command::Render { pack, episode, out, labels } => {
            render::run(&pack, &episode, &out, labels == crate::config::Labels::On)
        }
        Command::Serve(args) => serve::run(*args),
        Command::ServeFake(args) => serve_fake::run(args),
        Command::Rescore { run_dir } => replay::rescore(&run_dir),
        Command::Export { what } => export::run(what),
        Command::Summary { run_dir, format, out } => summary::run(&run_dir, &format, out.as_deref()),
        Command::Merge { run_dir } => merge::run(&run_dir),
        Command::ImportVigilRun { dir, out } => import_vigil::run(&dir, out.as_deref()),
        Command::Compare { run_1, run_2, json, episodes, svg } => {
            compare::run(&run_1, &run_2, json, episodes, svg.as_deref())
        }
        Command::Replay { recording, resim, png, rrd, spawn, env } => {
            replay::replay(&recording, resim, png.as_deref(), rrd.as_deref(), spawn, env.as_deref())
        }
        Command::EnvWorker(args) => env_worker::run(args),
        Command::CheckEnv(args) => check_env::run(&args),
        Command::Bench { steps, pack, env, env_workers: Some(n), .. } => bench::run_workers(steps, &pack, &env, n),
        Command::Bench { steps, pack, env, model_concurrency: None, .. } => bench::run(steps, &pack, &env),
        Command::Bench { pack, model_concurrency: Some(levels), latency_ms, record, external_fake, .. } => {
            record.check_available()?;
            bench::run_model(&levels, latency_ms, &pack, record, external_fake)
        }
    }
}

/// The exit status of a failure worth retrying (a model server down, a simulator that crashed, errored episodes,
/// shards still missing): engines requeue on it (Slurm `--requeue`, Kubernetes `podFailurePolicy`). Failures not
/// worth retrying (bad arguments, a pack or manifest that does not match, a server refusal no retry fixes) exit 2,
/// an interrupted run 130, and a complete one 0.
pub const EXIT_RETRY: u8 = 3;

/// A finished run's summaries (summary.json, .md and .svg in `dir`, recomputed from `results`) and its table on
/// stdout under `header`: what `run` and `merge` both end with.
pub fn publish(
    dir: &std::path::Path,
    pack: &praxis_agent::results::PackId,
    results: &[praxis_agent::results::EpisodeResult],
    header: &str,
    extra: &[(&str, serde_json::Value)],
) -> Result<()> {
    let scored: Vec<_> = results.iter().map(|r| r.scored()).collect();
    let summary = praxis_agent::score::aggregate(&scored);
    let measures = praxis_agent::interface::measures_of(results.iter().map(|r| &r.family));
    // A benchmark's own figures (VIGIL's Score, FR, NR, IL) follow praxis's table, and go into summary.json under
    // the benchmark's name.
    let benchmarks = praxis_agent::interface::benchmark_summaries(results);
    let mut extra = extra.to_vec();
    extra.extend(benchmarks.iter().map(|b| (b.name, b.json.clone())));
    let appendix: String = benchmarks.iter().map(|b| format!("\n{}", b.table)).collect();
    praxis_report::write_summaries(dir, pack, &summary, measures, header, &extra, &appendix)?;
    println!("{header}\n\n{}{appendix}", praxis_agent::score::summary_table(&summary, measures));
    Ok(())
}

/// `history = chat` is the function-call prompt's: a skill episode's history is its protocol's (EmbodiedBench's
/// `chat_history`), so asking for it there is refused rather than ignored.
pub fn check_history(config: &crate::config::RunConfig, episodes: &[praxis_episodes::Episode]) -> Result<()> {
    let chat = config.history == praxis_agent::prompt::HistoryLayout::Chat;
    if chat && let Some(e) = episodes.iter().find(|e| e.interface == praxis_episodes::import_eb::SKILLS) {
        anyhow::bail!(
            "--history chat shapes function-call prompts, and episode {} is a skill episode, whose planner keeps its \
             own history\nfix: drop --history, or for EmbodiedBench's planner pass --protocol-args \
             '{{\"chat_history\": true}}'",
            e.id
        );
    }
    Ok(())
}

/// Every episode of another harness's install is in it as the pack was imported (VIGIL's: the files' SHA-256),
/// where `--env-args`' `data_root` may name another copy; nothing runs otherwise.
pub fn check_installs(config: &crate::config::RunConfig, episodes: &[praxis_episodes::Episode]) -> Result<()> {
    let args: Option<serde_json::Value> = config.env_args.as_deref().and_then(|a| serde_json::from_str(a).ok());
    let root = args.as_ref().and_then(|a| a.get("data_root")).and_then(|r| r.as_str()).map(std::path::PathBuf::from);
    for e in episodes {
        praxis_episodes::import_vigil::check_install(e, root.as_deref())?;
    }
    Ok(())
}

/// `--families`: comma-separated codes of `known` (case-insensitive), or `all` (`None`: every family).
pub fn parse_families(text: &str, known: &[Family]) -> Result<Option<Vec<Family>>> {
    if text.trim().eq_ignore_ascii_case("all") {
        return Ok(None);
    }
    let codes: Vec<&str> = known.iter().map(|f| f.code()).collect();
    text.split(',')
        .map(|code| {
            known
                .iter()
                .find(|f| f.code().eq_ignore_ascii_case(code.trim()))
                .cloned()
                .ok_or_else(|| anyhow::anyhow!("unknown family {code:?}: use {}, or all", codes.join(", ")))
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

/// The families of `episodes`, in the order they first appear.
pub fn families_of(episodes: &[praxis_episodes::Episode]) -> Vec<Family> {
    let mut out: Vec<Family> = Vec::new();
    for e in episodes {
        if !out.contains(&e.family) {
            out.push(e.family.clone());
        }
    }
    out
}

/// Reads and validates a pack, failing with every problem listed.
pub fn load_valid_pack(path: &std::path::Path) -> Result<praxis_episodes::Pack> {
    let pack = praxis_episodes::read_pack(path)?;
    let mut list: Vec<String> = praxis_episodes::validate(&pack)
        .iter()
        .map(|p| format!("{}:{}: {}: {}", path.display(), p.line, p.episode, p.reason))
        .collect();
    // The interface names are praxis-agent's to know.
    for (e, line) in pack.episodes.iter().zip(&pack.lines) {
        if let Err(error) = praxis_agent::interface::of(&e.interface) {
            list.push(format!("{}:{line}: {}: {error}", path.display(), e.id));
        }
    }
    if !list.is_empty() {
        anyhow::bail!("{} problem(s) in the pack; nothing was run:\n{}", list.len(), list.join("\n"));
    }
    Ok(pack)
}

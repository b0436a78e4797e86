//! `praxis run PACK --model-url URL --model NAME`: a pack against a model server.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use praxis_agent::client::{ClientConfig, OpenAiClient, Sampling, ServerProfile};
use praxis_agent::episode_loop::LoopConfig;
use praxis_agent::prompt::{ImageFormat, ObservationMode, PROMPT_VERSION, PromptConfig};
use praxis_agent::results::{PackId, summary_json};
use praxis_agent::run_dir::RunManifest;
use praxis_agent::runner::{RunOptions, STOP_AFTER_ERRORED, run_pack, usage_summary};
use praxis_agent::score::{aggregate, summary_table};
use serde::Deserialize;

use crate::cli::RunArgs;

/// The TOML run config: every field optional; command-line flags override it.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RunConfigFile {
    model_url: Option<String>,
    model: Option<String>,
    profile: Option<String>,
    /// Name of the environment variable holding the API key (default PRAXIS_API_KEY, then OPENAI_API_KEY).
    api_key_env: Option<String>,
    concurrency: Option<usize>,
    out: Option<PathBuf>,
    families: Option<String>,
    timeout_secs: Option<f64>,
    max_retries: Option<u32>,
    stop_after_errored: Option<u32>,
    wait_for_server_secs: Option<u64>,
    observation: Option<ObservationMode>,
    feedback: Option<bool>,
    history_frames: Option<usize>,
    image_format: Option<ImageFormat>,
    tools: Option<bool>,
    plan_mode: Option<bool>,
    max_consecutive_invalid: Option<u32>,
    record: Option<String>,
    log_frames: Option<String>,
    sampling: Option<Sampling>,
}

fn api_key(env_name: Option<&str>) -> Option<String> {
    let names: Vec<&str> = match env_name {
        Some(n) => vec![n],
        None => vec!["PRAXIS_API_KEY", "OPENAI_API_KEY"],
    };
    names.into_iter().find_map(|n| std::env::var(n).ok().filter(|v| !v.is_empty()))
}

pub fn run(args: RunArgs) -> Result<ExitCode> {
    let file: RunConfigFile = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
            toml::from_str(&text).with_context(|| format!("{}: not a valid run config", path.display()))?
        }
        None => RunConfigFile::default(),
    };
    let Some(base_url) = args.model_url.clone().or(file.model_url.clone()) else {
        bail!("no model server: pass --model-url http://HOST:PORT/v1 (or model_url in --config)");
    };
    let Some(model) = args.model.clone().or(file.model.clone()) else {
        bail!("no model name: pass --model NAME, the name the server serves (GET {base_url}/models lists them)");
    };
    let profile_name = args.profile.clone().or(file.profile.clone()).unwrap_or_else(|| "vllm".into());
    let profile = ServerProfile::parse(&profile_name)
        .with_context(|| format!("unknown --profile {profile_name:?}: use vllm, sglang, llamacpp, ollama or openai"))?;

    let mut sampling = file.sampling.clone().unwrap_or_default();
    if let Some(t) = args.temperature {
        sampling.temperature = t;
    }
    if let Some(p) = args.top_p {
        sampling.top_p = p;
    }
    if let Some(k) = args.top_k {
        sampling.top_k = Some(k);
    }
    if let Some(m) = args.max_tokens {
        sampling.max_tokens = m;
    }
    if args.no_thinking {
        sampling.enable_thinking = Some(false);
    }
    let observation = match &args.observation {
        Some(o) => serde_json::from_value(serde_json::Value::String(o.clone()))
            .with_context(|| format!("unknown --observation {o:?}: use image, text or both"))?,
        None => file.observation.unwrap_or(ObservationMode::Image),
    };
    let image_format = match &args.image_format {
        Some(f) => serde_json::from_value(serde_json::Value::String(f.clone()))
            .with_context(|| format!("unknown --image-format {f:?}: use jpeg or png"))?,
        None => file.image_format.unwrap_or(ImageFormat::Jpeg),
    };
    let loop_config = LoopConfig {
        prompt: PromptConfig {
            observation,
            history_frames: args.history_frames.or(file.history_frames).unwrap_or(0),
            feedback: args.feedback || file.feedback.unwrap_or(false),
            image_format,
            max_steps_per_move: 5,
        },
        sampling,
        tools: !args.no_tools && file.tools.unwrap_or(true),
        plan_mode: args.plan || file.plan_mode.unwrap_or(false),
        max_consecutive_invalid: file.max_consecutive_invalid.unwrap_or(10),
    };

    let pack = super::load_valid_pack(&args.pack)?;
    let mut episodes = pack.episodes.clone();
    if let Some(families) = args.families.as_ref().or(file.families.as_ref()) {
        let keep = super::parse_families(families)?;
        episodes.retain(|e| keep.contains(&e.family));
    }
    let name = pack.manifest.name.clone();
    let out = args.out.clone().or(file.out.clone()).unwrap_or_else(|| {
        let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
        let safe: String =
            model.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '.' { c } else { '_' }).collect();
        PathBuf::from("runs").join(format!("{name}-{safe}-{secs}"))
    });
    let envs = super::envs::factory(&args.env)?;
    let mut manifest = RunManifest::new(&pack.manifest, &model, &base_url, profile, &loop_config, &episodes);
    manifest.env = envs.name().to_string();
    manifest.git_revision = Some(env!("PRAXIS_GIT_REVISION").to_string()).filter(|s| !s.is_empty());
    let mut client_config = ClientConfig::new(&base_url, &model, profile);
    client_config.api_key = api_key(file.api_key_env.as_deref());
    if let Some(t) = args.timeout_secs.or(file.timeout_secs) {
        client_config.timeout_secs = t;
    }
    if let Some(r) = args.max_retries.or(file.max_retries) {
        client_config.max_retries = r;
    }
    let record = if args.rerun {
        super::parse_record("mcap+rerun")?
    } else {
        super::parse_record(args.record.as_deref().or(file.record.as_deref()).unwrap_or("mcap"))?
    };
    let options = RunOptions {
        concurrency: args.concurrency.or(file.concurrency).unwrap_or(16),
        resume: args.resume,
        retry_errored: args.retry_errored,
        progress: true,
        record,
        env: envs,
        log_frames: match args.log_frames.as_deref().or(file.log_frames.as_deref()) {
            Some(text) => Some(parse_log_frames(text)?),
            None => None,
        },
        stop_after_errored: args.stop_after_errored.or(file.stop_after_errored).unwrap_or(STOP_AFTER_ERRORED),
        wait_for_server_secs: args.wait_for_server_secs.or(file.wait_for_server_secs).unwrap_or(0),
    };

    let runtime = tokio::runtime::Runtime::new()?;
    let finished = runtime.block_on(async {
        let client = Arc::new(OpenAiClient::new(client_config)?);
        // Ctrl-C drops the run between two writes (each finished episode is written and flushed at once), so
        // what finished is on disk and the episodes in flight run again on --resume.
        tokio::select! {
            report = run_pack(client, &name, &episodes, &manifest, &loop_config, &out, &options) => {
                report.map(Some).map_err(anyhow::Error::from)
            }
            Ok(()) = tokio::signal::ctrl_c() => Ok(None),
        }
    })?;
    let Some(report) = finished else {
        runtime.shutdown_background();
        eprintln!("interrupted: every finished episode is saved in {}; continue with --resume", out.display());
        return Ok(ExitCode::from(130));
    };

    let scored: Vec<_> = report.results.iter().map(|r| r.scored()).collect();
    let summary = aggregate(&scored);
    let usage = usage_summary(&report.usage);
    let header = format!(
        "# {name} ({} episodes, sha256 {}), model {model} via {} ({})\n\nprompt {PROMPT_VERSION} ({}), requests {}, \
         attempts {}, prompt tokens {}, completion tokens {}, latency p50 {} ms, p90 {} ms",
        report.results.len(),
        pack.manifest.sha256,
        base_url,
        profile.as_str(),
        &manifest.prompt_sha256[..12],
        usage.requests,
        usage.attempts,
        usage.prompt_tokens,
        usage.completion_tokens,
        usage.latency_p50_ms,
        usage.latency_p90_ms
    );
    let pack_id = PackId { name: name.clone(), sha256: pack.manifest.sha256.clone() };
    write_summaries(&out, &pack_id, &summary, &header, &usage)?;
    println!("{header}\n\n{}", summary_table(&summary));
    println!(
        "{} episodes ({} already done) in {:.1} s, {:.1} steps/s; run directory {}",
        report.results.len(),
        report.skipped,
        report.wall_secs,
        report.steps as f64 / report.wall_secs.max(1e-9),
        out.display()
    );
    let errored = report.results.iter().filter(|r| r.error.is_some()).count();
    if errored > 0 {
        // Scripts must not take a run with server or backend failures for a finished one.
        eprintln!(
            "{errored} episode(s) errored (server or backend failures, left out of W and B): once the cause is fixed, \
             rerun with --retry-errored --out {}",
            out.display()
        );
        return Ok(ExitCode::from(3));
    }
    Ok(ExitCode::SUCCESS)
}

/// Summary files beside the runner's results.jsonl (which it has already written in pack order).
fn write_summaries(
    out: &std::path::Path,
    pack: &PackId,
    summary: &praxis_agent::score::Summary,
    header: &str,
    usage: &praxis_agent::runner::UsageSummary,
) -> Result<()> {
    // The same shape as a policy run's summary.json, plus the model's usage.
    let json = summary_json(pack, summary, &[("usage", serde_json::to_value(usage)?)])?;
    std::fs::write(out.join("summary.json"), json)?;
    std::fs::write(out.join("summary.md"), format!("{header}\n\n{}", summary_table(summary)))?;
    Ok(())
}

/// `--log-frames SCALE:QUALITY`, e.g. `2:70` (half size, JPEG quality 70).
fn parse_log_frames(text: &str) -> Result<praxis_agent::episode_loop::LogFrames> {
    let bad = || {
        anyhow::anyhow!("--log-frames {text:?}: use SCALE:QUALITY with SCALE 1, 2 or 4 and QUALITY 1-100 (e.g. 2:70)")
    };
    let (scale, quality) = text.split_once(':').ok_or_else(bad)?;
    let scale: u32 = scale.trim().parse().map_err(|_| bad())?;
    let jpeg_quality: u8 = quality.trim().parse().map_err(|_| bad())?;
    if ![1, 2, 4].contains(&scale) || !(1..=100).contains(&jpeg_quality) {
        return Err(bad());
    }
    Ok(praxis_agent::episode_loop::LogFrames { scale, jpeg_quality })
}

//! `praxis run PACK`: a pack with a model (`--model-url URL --model NAME`) or a built-in policy (`--policy`), one
//! run path for both: the runner, the run directory, recordings, resume, and the same summaries.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{Result, bail};
use praxis_agent::actor::{Actor, ActorManifest, ModelActor, PolicyActor};
use praxis_agent::client::{ClientConfig, ImageProbe, ModelError, OpenAiClient};
use praxis_agent::prompt::{ObservationMode, PROMPT_VERSION};
use praxis_agent::results::PackId;
use praxis_agent::run_dir::ShardEntry;
use praxis_agent::run_dir::{RunDirError, RunManifest};
use praxis_agent::runner::{RunError, RunOptions, RunReport, Watcher, run_pack, usage_summary};
use praxis_agent::shards::ShardDir;
use praxis_episodes::shard::{Shard, attempt_id};
use praxis_episodes::{Episode, Pack};

use super::EXIT_RETRY;

use crate::cli::RunArgs;
use crate::config::{EnvWorkers, MODEL_CONCURRENCY, ProtocolName, RunConfig};

pub fn run(args: RunArgs) -> Result<ExitCode> {
    let pack = super::load_valid_pack(&args.pack)?;
    let interface = praxis_agent::interface::of_episodes(&pack.episodes)?;
    let flags = args.settings.overrides();
    let mut config = RunConfig::resolve(args.config.as_deref(), flags.clone(), interface)?;
    if config.protocol == ProtocolName::Embodiedbench {
        // Its decoding and PNG frames are the defaults the file and the flags go over.
        config = RunConfig::resolve_over(RunConfig::embodiedbench_base(), args.config.as_deref(), flags, interface)?;
    }
    let mut episodes = pack.episodes.clone();
    let known = super::families_of(&episodes);
    if let Some(keep) = config.families.as_deref().map(|f| super::parse_families(f, &known)).transpose()?.flatten() {
        episodes.retain(|e| keep.contains(&e.family));
    }
    super::check_history(&config, &episodes)?;
    super::check_installs(&config, &episodes)?;
    if config.preset.is_some()
        && let Some(e) = episodes.iter().find(|e| e.interface.as_str() != interface.name())
    {
        bail!(
            "--preset names a protocol of the {} interface, and episode {} is in the {} interface\nfix: run a pack \
             of one interface (praxis pack validate lists each episode's), or drop --preset",
            interface.name(),
            e.id,
            e.interface.as_str()
        );
    }
    config.record.check_available()?;
    let log_frames = config.log_frames.as_deref().map(parse_log_frames).transpose()?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    // A policy only computes: more episodes in flight than cores gains nothing.
    let concurrency = config.concurrency.unwrap_or(if config.policy.is_some() { cores } else { MODEL_CONCURRENCY });
    let setup = super::envs::EnvSetup::of(&config, config.env_pool.unwrap_or(concurrency).min(concurrency))?;
    config.env_workers = EnvWorkers::Count(setup.workers);
    let envs = super::envs::factory(&config.env, config.env_args.as_deref(), &setup)?;
    let options = RunOptions {
        concurrency,
        resume: args.resume,
        retry_errored: args.retry_errored,
        foreign_dir: args.reuse_dir,
        watcher: Some(Watcher(Arc::new(praxis_report::TerminalProgress::new(interface.measures())))),
        record: config.record,
        env: envs,
        log_frames,
        stop_after_errored: config.stop_after_errored,
        wait_for_server_secs: config.wait_for_server_secs,
        max_total_tokens: config.max_total_tokens,
        env_threads: config.env_threads.unwrap_or(cores).max(1),
        env_pool: config.env_pool,
    };
    let shard = match args.shard.as_deref() {
        None => None,
        Some("auto") => Some(Shard::from_env(|k| std::env::var(k).ok())?),
        Some(text) => Some(Shard::parse(text)?),
    };
    if shard.is_some() && config.out.is_none() {
        bail!("a sharded run needs --out: the run directory every shard writes under (on a shared file system)");
    }
    let job = Job { pack: &pack, episodes: &episodes, config: &config, shard, server_version: None };
    match (config.policy, &config.model_url) {
        (Some(_), Some(_)) => bail!("choose one actor: --policy or --model-url, not both"),
        (Some(kind), None) => {
            let header = format!("policy {}, env {}", kind.as_str(), options.env.name());
            job.run(Arc::new(PolicyActor::new(kind)), &header, &options)
        }
        (None, Some(base_url)) => {
            let Some(model) = &config.model else {
                bail!(
                    "no model name: pass --model NAME, the name the server serves (GET {base_url}/models lists them)"
                );
            };
            let mut settings = config.model_settings();
            super::protocol::apply(&config, model, &episodes, &mut settings)?;
            let manifest = ActorManifest::model(model, base_url, config.profile, &settings, interface);
            let mut client = ClientConfig::new(base_url, model, config.profile);
            client.api_key = api_key(config.api_key_env.as_deref());
            client.timeout_secs = config.timeout_secs;
            client.max_retries = config.max_retries;
            client.max_reply_bytes = config.max_reply_bytes;
            client.needs_images = settings.prompt.observation != ObservationMode::Text;
            client.needs_context_tokens = episodes
                .iter()
                .map(|e| praxis_agent::interface::of_checked(&e.interface).context_tokens(&settings, e))
                .max();
            if client.needs_images {
                client.image_probe = image_probe(&settings, &episodes);
            }
            let header = format!(
                "model {model} via {base_url} ({}), prompt {} ({}), env {}",
                config.profile.as_str(),
                match &manifest {
                    ActorManifest::Model { prompt_version, .. } => prompt_version.as_str(),
                    ActorManifest::Policy { .. } | ActorManifest::Served { .. } => PROMPT_VERSION,
                },
                match &manifest {
                    ActorManifest::Model { prompt_sha256, .. } => prompt_sha256.get(..12).unwrap_or(prompt_sha256),
                    ActorManifest::Policy { .. } | ActorManifest::Served { .. } => "",
                },
                options.env.name()
            );
            let client = Arc::new(OpenAiClient::new(client)?);
            let version = tokio::runtime::Runtime::new()?.block_on(client.server_version());
            let job = Job { server_version: Some(version.unwrap_or_else(|| "not said".into())), ..job };
            let actor = ModelActor::new(client, settings, manifest);
            job.run(Arc::new(actor), &header, &options)
        }
        (None, None) => bail!(
            "choose what acts: --policy oracle|random, or a model with --model-url URL --model NAME (or --config FILE)"
        ),
    }
}

/// What every run of a pack shares, whoever acts.
struct Job<'a> {
    pack: &'a Pack,
    episodes: &'a [Episode],
    config: &'a RunConfig,
    shard: Option<Shard>,
    /// What the model server says its version is (for the fingerprint; `None` for a policy).
    server_version: Option<String>,
}

impl Job<'_> {
    fn run<A: Actor>(&self, actor: Arc<A>, header: &str, options: &RunOptions) -> Result<ExitCode> {
        let name = self.pack.manifest.name.clone();
        let mut manifest = RunManifest::new(&self.pack.manifest, actor.manifest(), self.episodes);
        manifest.env = options.env.name().to_string();
        manifest.git_revision = Some(env!("PRAXIS_GIT_REVISION").to_string()).filter(|s| !s.is_empty());
        manifest.config = serde_json::to_value(self.config)?;
        manifest.fingerprint = praxis_agent::fingerprint::fingerprint(&manifest);
        if let Some(version) = &self.server_version {
            manifest.fingerprint.insert("server_version".into(), version.clone());
        }
        let interface = praxis_agent::interface::of_episodes(self.episodes)?;
        if let Some(preset) = self.config.preset.as_deref().and_then(|name| interface.preset(name)) {
            manifest.fingerprint.insert("preset".into(), preset.label.into());
        }
        let out = self.config.out.clone().unwrap_or_else(|| default_out(&name, manifest.actor.name()));
        if let Some(shard) = self.shard {
            return self.run_shard(actor, shard, manifest, header, &out, options);
        }
        match execute(actor, &name, self.episodes, &manifest, &out, options)? {
            Some(report) => self.finish(&report, &manifest, header, &out),
            None => Ok(ExitCode::from(130)),
        }
    }

    /// One shard of the run: its episodes not yet finished by an earlier attempt, in this attempt's own directory;
    /// the shard is marked complete once none is left unfinished.
    fn run_shard<A: Actor>(
        &self,
        actor: Arc<A>,
        shard: Shard,
        mut manifest: RunManifest,
        header: &str,
        root: &Path,
        options: &RunOptions,
    ) -> Result<ExitCode> {
        let mine: Vec<Episode> = shard.select(self.episodes).into_iter().cloned().collect();
        let attempt = attempt_id(|k| std::env::var(k).ok());
        manifest.shard = Some(ShardEntry {
            index: shard.index,
            count: shard.count,
            episodes: mine.iter().map(|e| e.id.clone()).collect(),
        });
        manifest.attempt = Some(attempt.clone());
        let dir = ShardDir { root: root.to_path_buf(), shard };
        let done = dir.earlier(&manifest)?;
        if let Some(c) = dir.completion()? {
            println!("shard {} is complete (by attempt {}): nothing to do", shard.dir_name(), c.attempt);
            return Ok(ExitCode::SUCCESS);
        }
        let todo: Vec<Episode> = mine.iter().filter(|e| !done.contains_key(&e.id)).cloned().collect();
        let attempt_dir = dir.attempt_dir(&attempt);
        let options =
            RunOptions { resume: options.resume || attempt_dir.join("manifest.json").exists(), ..options.clone() };
        eprintln!(
            "shard {}: {} episodes, {} finished by earlier attempts; attempt {attempt}",
            shard.dir_name(),
            mine.len(),
            done.len()
        );
        let Some(report) = execute(actor, &manifest.pack.clone(), &todo, &manifest, &attempt_dir, &options)? else {
            return Ok(ExitCode::from(130));
        };
        let code = self.finish(&report, &manifest, header, &attempt_dir)?;
        let finished = report.results.iter().filter(|r| r.error.is_none()).count() + done.len();
        if finished == mine.len() {
            dir.complete(&attempt, mine.len())?;
            println!("shard {} complete: {} episodes", shard.dir_name(), mine.len());
            return Ok(ExitCode::SUCCESS);
        }
        Ok(if code == ExitCode::SUCCESS { ExitCode::from(EXIT_RETRY) } else { code })
    }

    /// The summaries, the table, and the exit status of a finished run.
    fn finish(&self, report: &RunReport, manifest: &RunManifest, header: &str, out: &Path) -> Result<ExitCode> {
        let m = &self.pack.manifest;
        let mut header = format!("# {} ({} episodes, sha256 {}), {header}", m.name, report.results.len(), m.sha256);
        let mut extra = Vec::new();
        if let ActorManifest::Model { .. } = manifest.actor {
            let usage = usage_summary(&report.usage);
            header.push_str(&format!(
                "\n\nrequests {}, attempts {}, prompt tokens {}, completion tokens {}, latency p50 {} ms, p90 {} ms",
                usage.requests,
                usage.attempts,
                usage.prompt_tokens,
                usage.completion_tokens,
                usage.latency_p50_ms,
                usage.latency_p90_ms
            ));
            extra.push(("usage", serde_json::to_value(&usage)?));
        }
        let pack_id = PackId { name: m.name.clone(), sha256: m.sha256.clone() };
        super::publish(out, &pack_id, &report.results, &header, &extra)?;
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
                "{errored} episode(s) errored (server or backend failures, left out of W and B): once the cause is \
                 fixed, rerun with --retry-errored --out {}",
                out.display()
            );
            return Ok(ExitCode::from(3));
        }
        Ok(ExitCode::SUCCESS)
    }
}

/// Runs `episodes` into `dir`; `None` when Ctrl-C stopped it. Ctrl-C drops the run between two writes (each
/// finished episode is written and flushed at once), so what finished is on disk and the episodes in flight run
/// again on --resume.
fn execute<A: Actor>(
    actor: Arc<A>,
    pack: &str,
    episodes: &[Episode],
    manifest: &RunManifest,
    dir: &Path,
    options: &RunOptions,
) -> Result<Option<RunReport>> {
    let runtime = tokio::runtime::Runtime::new()?;
    let finished = runtime.block_on(async {
        tokio::select! {
            report = run_pack(actor, pack, episodes, manifest, dir, options) => report.map(Some),
            Ok(()) = tokio::signal::ctrl_c() => Ok(None),
        }
    });
    match finished {
        Ok(Some(report)) => Ok(Some(report)),
        Ok(None) => {
            runtime.shutdown_background();
            eprintln!("interrupted: every finished episode is saved in {}; continue with --resume", dir.display());
            Ok(None)
        }
        Err(e) => Err(with_flags(e, dir)),
    }
}

/// A failure worth retrying (exit [`EXIT_RETRY`]): the server or the backend is down, not the input wrong.
#[derive(Debug)]
pub struct Retryable(pub anyhow::Error);

impl std::fmt::Display for Retryable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.0)
    }
}

impl std::error::Error for Retryable {}

/// The runner's error with the flags that continue from it: the library names no flags.
fn with_flags(e: RunError, out: &Path) -> anyhow::Error {
    // A server that is down may come back; one that refused the key or cannot take the run's images will not.
    let retryable = matches!(
        e,
        RunError::Server(ModelError::Unreachable { .. } | ModelError::Exhausted { .. })
            | RunError::Env(_)
            | RunError::ErroredInARow { .. }
            | RunError::TokenCap { .. }
    );
    let dir = out.display();
    let fix = match &e {
        RunError::Dir(RunDirError::Exists { .. }) => "pass --resume to continue it, or choose another --out".into(),
        RunError::Dir(RunDirError::NotAManifest { .. } | RunDirError::OtherSettings { .. }) => {
            "for a new run, choose another --out".into()
        }
        RunError::Dir(RunDirError::NotARun { .. }) => {
            "choose a new or empty --out, or pass --reuse-dir to write the run into it anyway".into()
        }
        RunError::ErroredInARow { .. } => format!("rerun with --retry-errored --out {dir}"),
        RunError::Fatal { .. } => format!("rerun with --resume --out {dir}"),
        RunError::TokenCap { .. } => {
            format!("to go on, rerun with --resume --out {dir} and a higher --max-total-tokens")
        }
        _ if retryable => return Retryable(e.into()).into(),
        _ => return e.into(),
    };
    let e = anyhow::anyhow!("{e}\n{fix}");
    if retryable { Retryable(e).into() } else { e }
}

pub(super) fn default_out(pack: &str, actor: &str) -> PathBuf {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    PathBuf::from("runs").join(format!("{pack}-{}-{secs}", praxis_episodes::to_name(actor, "model")))
}

fn api_key(env_name: Option<&str>) -> Option<String> {
    let names: Vec<&str> = match env_name {
        Some(n) => vec![n],
        None => vec!["PRAXIS_API_KEY", "OPENAI_API_KEY"],
    };
    names.into_iter().find_map(|n| std::env::var(n).ok().filter(|v| !v.is_empty()))
}

/// `--log-frames SCALE:QUALITY`, e.g. `2:70` (half size, JPEG quality 70).
pub(super) fn parse_log_frames(text: &str) -> Result<praxis_agent::episode_loop::LogFrames> {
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

/// A frame as the run sends it (640x480, every backend's default size, black: a server's image token count depends
/// on the size and the encoding, not the pixels), and the most one request carries: the frame and its
/// `history_frames` earlier ones, or with `--history chat` every frame of the longest episode.
fn image_probe(settings: &praxis_agent::actor::ModelSettings, episodes: &[Episode]) -> Option<ImageProbe> {
    let frame = praxis_envs::Frame::black(640, 480);
    let encoded = praxis_frames::encode_frame(&frame, settings.prompt.image_format).ok()?;
    let per_request = match settings.prompt.history {
        praxis_agent::prompt::HistoryLayout::Log => settings.prompt.history_frames as u32 + 1,
        praxis_agent::prompt::HistoryLayout::Chat => episodes.iter().map(|e| e.max_steps).max().unwrap_or(1),
    };
    Some(ImageProbe { data_url: encoded.data_url(), per_request })
}

//! `praxis serve PACK`: the pack's episodes as an OpenEnv environment server (praxis-serve), with `praxis run`'s
//! settings for the prompt each turn shows, the reading of replies, the backend and the recordings; on SIGTERM or
//! Ctrl-C, the plays in progress are written, the summaries published, and the table printed.

use std::io::Write;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use praxis_agent::actor::ActorManifest;
use praxis_agent::results::PackId;
use praxis_agent::run_dir::RunManifest;
use praxis_serve::{ServeOptions, Server};

use crate::cli::ServeArgs;
use crate::config::{ProtocolName, RunConfig};

/// Flags of `praxis run` that choose who acts or pace a run: the client acts, at its own pace.
const RUN_ONLY: [&str; 12] = [
    "policy",
    "model_url",
    "concurrency",
    "env_pool",
    "stop_after_errored",
    "wait_for_server_secs",
    "max_total_tokens",
    "timeout_secs",
    "max_retries",
    "max_reply_bytes",
    "protocol_args",
    // The client's own server gave the tokens, if any: a trainer keeps them on its side.
    "record_tokens",
];

pub fn run(args: ServeArgs) -> Result<ExitCode> {
    let pack = super::load_valid_pack(&args.pack)?;
    let interface = praxis_agent::interface::of_episodes(&pack.episodes)?;
    let flags = args.settings.overrides();
    if let Some(given) = RUN_ONLY.iter().find(|k| !flags[**k].is_null()) {
        bail!(
            "--{} is a praxis run setting: praxis serve's agent is its client, which acts and paces itself",
            given.replace('_', "-")
        );
    }
    let mut config = RunConfig::resolve(args.config.as_deref(), flags, interface)?;
    if config.protocol == ProtocolName::Embodiedbench {
        bail!(
            "--protocol embodiedbench is not served yet: its prompt comes from EmbodiedBench's planner through the \
             Python bridge, which praxis serve does not load; serve praxis's own protocol, or run the model with \
             praxis run --protocol embodiedbench"
        );
    }
    if config.record_tokens {
        bail!("record_tokens records a model server's tokens; praxis serve's client keeps its own: drop it");
    }
    if config.policy.is_some() || config.model_url.is_some() {
        bail!("the config file names an actor (policy or model_url): praxis serve's agent is its client; drop them");
    }
    let mut episodes = pack.episodes.clone();
    let known = super::families_of(&episodes);
    if let Some(keep) = config.families.as_deref().map(|f| super::parse_families(f, &known)).transpose()?.flatten() {
        episodes.retain(|e| keep.contains(&e.family));
    }
    super::check_history(&config, &episodes)?;
    super::check_installs(&config, &episodes)?;
    config.record.check_available()?;
    let log_frames = config.log_frames.as_deref().map(super::run::parse_log_frames).transpose()?;
    let setup = super::envs::EnvSetup::of(&config, args.max_sessions)?;
    config.env_workers = crate::config::EnvWorkers::Count(setup.workers);
    let env = super::envs::factory(&config.env, config.env_args.as_deref(), &setup)?;
    let settings = config.model_settings();
    let interface = praxis_agent::interface::of_episodes(&episodes)?;
    let actor = ActorManifest::served("openenv", &settings, interface);
    let mut manifest = RunManifest::new(&pack.manifest, actor, &episodes);
    manifest.env = env.name().to_string();
    manifest.git_revision = Some(env!("PRAXIS_GIT_REVISION").to_string()).filter(|s| !s.is_empty());
    let mut recorded = serde_json::to_value(&config)?;
    recorded["reward"] = serde_json::json!(args.reward.as_str());
    manifest.config = recorded;
    manifest.fingerprint = praxis_agent::fingerprint::fingerprint(&manifest);
    let name = pack.manifest.name.clone();
    let out = config.out.clone().unwrap_or_else(|| super::run::default_out(&name, "served"));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let options = ServeOptions {
        episodes,
        settings,
        profile: config.profile,
        model: config.model.clone().unwrap_or_else(|| "model".into()),
        reward: args.reward,
        env,
        env_threads: config.env_threads.unwrap_or(cores).max(1),
        record: config.record,
        log_frames,
        max_sessions: args.max_sessions,
        idle_timeout_secs: args.idle_timeout_secs,
        max_message_bytes: args.max_message_bytes,
        manifest,
        out: out.clone(),
    };
    let served = options.episodes.len();
    let reward = args.reward.as_str();
    let runtime = tokio::runtime::Runtime::new()?;
    let backend = options.env.name().to_string();
    let report = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind((args.host.as_str(), args.port))
            .await
            .with_context(|| format!("cannot listen on {}:{}", args.host, args.port))?;
        let addr = listener.local_addr()?;
        let server = Server::new(options).await?;
        // One line a script can read the address from, printed once the server can serve.
        println!(
            "praxis serve: OpenEnv sessions at ws://{addr}/ws (http://{addr}); pack {name}, {served} episodes, \
             reward {reward}, env {backend}, run directory {}",
            out.display()
        );
        std::io::stdout().flush()?;
        server.serve(listener, stop_signal()).await.map_err(anyhow::Error::from)
    })?;
    if report.sessions_left > 0 {
        eprintln!("{} session(s) did not close within 30 s; their plays may be missing", report.sessions_left);
    }
    let header = format!(
        "# {name} ({} plays, sha256 {}), served over OpenEnv, reward {reward}",
        report.results.len(),
        pack.manifest.sha256
    );
    let pack_id = PackId { name, sha256: pack.manifest.sha256.clone() };
    super::publish(&out, &pack_id, &report.results, &header, &[])?;
    println!("{} plays; run directory {}", report.results.len(), out.display());
    Ok(ExitCode::SUCCESS)
}

/// Resolves on SIGTERM (how engines and `kill` stop a server) or Ctrl-C.
async fn stop_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        if let Ok(mut term) = signal(SignalKind::terminate()) {
            tokio::select! {
                _ = term.recv() => {}
                _ = tokio::signal::ctrl_c() => {}
            }
            return;
        }
    }
    let _ = tokio::signal::ctrl_c().await;
}

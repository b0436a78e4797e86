//! Shared helpers for the integration tests.

use std::path::PathBuf;
use std::sync::OnceLock;

use praxis_episodes::{Pack, read_pack};

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The committed calls-mini pack, read once.
pub fn calls_mini() -> &'static Pack {
    static PACK: OnceLock<Pack> = OnceLock::new();
    PACK.get_or_init(|| read_pack(&root().join("episodes/packs/calls-mini.jsonl")).expect("calls-mini reads"))
}

/// Where tests may write files a person can look at afterwards: an empty folder (what an earlier run left is
/// removed first, so every file there is this run's).
pub fn artefacts(name: &str) -> PathBuf {
    let dir = root().join("target").join("praxis-test-artefacts").join(name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).expect("clearing the artefact dir");
    }
    std::fs::create_dir_all(&dir).expect("artefact dir");
    dir
}

/// The praxis binary built for these tests.
pub fn praxis() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_praxis"))
}

/// A fresh built-in world.
pub fn house() -> praxis_house::HouseWorld {
    praxis_house::HouseWorld::new(praxis_house::HouseConfig::default())
}

/// A factory of built-in worlds.
pub fn house_envs() -> praxis_envs::EnvFactory {
    praxis_house::env_factory(praxis_house::HouseConfig::default())
}

/// Runs `episodes` with a model behind `client`, asked with `settings`, as `praxis run` does; the model's identity
/// is the one in `manifest`.
pub async fn run_model<C: praxis_agent::client::ModelClient>(
    client: std::sync::Arc<C>,
    pack: &str,
    episodes: &[praxis_episodes::Episode],
    manifest: &praxis_agent::run_dir::RunManifest,
    settings: &praxis_agent::actor::ModelSettings,
    dir: &std::path::Path,
    options: &praxis_agent::runner::RunOptions,
) -> Result<praxis_agent::runner::RunReport, praxis_agent::runner::RunError> {
    let actor = praxis_agent::actor::ModelActor::new(client, settings.clone(), manifest.actor.clone());
    praxis_agent::runner::run_pack(std::sync::Arc::new(actor), pack, episodes, manifest, dir, options).await
}

/// Runs `episodes` of calls-mini with a built-in policy on `envs` into `dir` (`concurrency` in flight, recording
/// `record`), as `praxis run --policy` does.
pub fn run_policy(
    kind: praxis_agent::actor::PolicyKind,
    episodes: &[praxis_episodes::Episode],
    concurrency: usize,
    record: praxis_episodes::record::RecordMode,
    envs: praxis_envs::EnvFactory,
    dir: &std::path::Path,
) -> praxis_agent::runner::RunReport {
    let actor = praxis_agent::actor::PolicyActor::new(kind);
    let mut manifest = praxis_agent::run_dir::RunManifest::new(
        &calls_mini().manifest,
        praxis_agent::actor::Actor::manifest(&actor),
        episodes,
    );
    manifest.env = envs.name().to_string();
    let options =
        praxis_agent::runner::RunOptions { concurrency, record, ..praxis_agent::runner::RunOptions::new(envs) };
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime
        .block_on(praxis_agent::runner::run_pack(
            std::sync::Arc::new(actor),
            "calls-mini",
            episodes,
            &manifest,
            dir,
            &options,
        ))
        .unwrap()
}

/// Runs `episodes` of calls-mini against a fake model server at `base_url` into `dir`, with `config` and `options`
/// (the manifest names `options.env`'s backend).
pub async fn run_on_fake(
    base_url: &str,
    episodes: &[praxis_episodes::Episode],
    config: &praxis_agent::actor::ModelSettings,
    dir: &std::path::Path,
    options: &praxis_agent::runner::RunOptions,
) -> praxis_agent::runner::RunReport {
    use praxis_agent::client::{ClientConfig, OpenAiClient, ServerProfile};
    let mut manifest = praxis_agent::run_dir::RunManifest::for_model(
        &calls_mini().manifest,
        "fake",
        base_url,
        ServerProfile::Vllm,
        config,
        episodes,
    );
    manifest.env = options.env.name().to_string();
    let client =
        std::sync::Arc::new(OpenAiClient::new(ClientConfig::new(base_url, "fake", ServerProfile::Vllm)).unwrap());
    run_model(client, "calls-mini", episodes, &manifest, config, dir, options).await.unwrap()
}

/// The project's Python (the .venv scripts/setup.sh makes, or PRAXIS_VENV).
pub fn project_python() -> Option<PathBuf> {
    let venv = std::env::var_os("PRAXIS_VENV").map(PathBuf::from).unwrap_or_else(|| root().join(".venv"));
    let python = venv.join("bin").join("python");
    python.exists().then_some(python)
}

/// The privileged oracle for an episode, as the packs were generated with.
pub fn oracle(e: &praxis_episodes::Episode) -> praxis_house::OraclePolicy {
    e.oracle()
}

/// A pack of two pixel-grounding and two approach-and-interact episodes, generated into `dir`.
pub fn small_pack(dir: &std::path::Path) -> PathBuf {
    let pack = dir.join("small.jsonl");
    let out = praxis()
        .args(["pack", "generate", "--suite", "calls", "--families", "PG,AI", "--per-family", "2", "--out"])
        .arg(&pack)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    pack
}

/// A command's stdout then stderr, as text.
pub fn text(out: &std::process::Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr))
}

//! `--env`: which backend episodes run on, and where a Python backend's envs live (`--env-workers`).

use std::path::PathBuf;

use anyhow::Result;
use praxis_envs::EnvFactory;
use praxis_house::HouseConfig;

use crate::config::{EnvWorkers, Labels, RunConfig};

/// How a run's envs are made: what they draw, where a Python backend's live, and what they import.
#[derive(Debug, Clone)]
pub struct EnvSetup {
    /// `--labels`: category text on the frames (the backends that draw it: house, mujoco).
    pub labels: bool,
    /// Worker processes (0: in praxis's own process).
    pub workers: usize,
    /// `--env-python`.
    pub python: Option<PathBuf>,
    /// `--env-worker-memory-mb`.
    pub memory_mb: Option<u64>,
    /// `--env-worker-exe`.
    pub exe: Option<PathBuf>,
    /// `--env-step-timeout-secs`.
    pub step_timeout: Option<std::time::Duration>,
}

impl Default for EnvSetup {
    fn default() -> Self {
        Self { labels: true, workers: 0, python: None, memory_mb: None, exe: None, step_timeout: None }
    }
}

impl EnvSetup {
    /// In praxis's own process, with labels.
    pub fn in_process() -> Self {
        Self::default()
    }

    /// A run's or a server's, with `envs_in_flight` envs alive at most. The built-in world always runs in process
    /// (pure Rust on praxis's env threads: nothing to isolate and no interpreter lock to escape).
    pub fn of(config: &RunConfig, envs_in_flight: usize) -> Result<Self> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let workers = if config.env == "house" {
            if matches!(config.env_workers, EnvWorkers::Count(n) if n > 0) {
                anyhow::bail!(
                    "--env-workers is for Python backends: the built-in house runs on praxis's own env threads \
                     (--env-threads), with nothing native to crash and no interpreter lock; drop --env-workers"
                );
            }
            0
        } else {
            config.env_workers.resolve(envs_in_flight, cores)
        };
        let step_timeout = match config.env_step_timeout_secs {
            None => None,
            Some(secs) if !(secs.is_finite() && secs > 0.0) => {
                anyhow::bail!("--env-step-timeout-secs {secs}: give a number of seconds above 0")
            }
            Some(_) if workers == 0 => anyhow::bail!(
                "--env-step-timeout-secs kills an env worker whose step does not return, and this run has none (the \
                 built-in house, or --env-workers 0, runs envs in praxis's own process)\nfix: run a Python backend \
                 with --env-workers N, or drop --env-step-timeout-secs"
            ),
            Some(secs) => Some(std::time::Duration::from_secs_f64(secs)),
        };
        Ok(Self {
            labels: config.labels == Labels::On,
            workers,
            python: config.env_python.clone(),
            memory_mb: config.env_worker_memory_mb,
            exe: config.env_worker_exe.clone(),
            step_timeout,
        })
    }
}

/// The factory for `--env house|mujoco|py:package.module:Class`, with `--env-args` (a JSON object of
/// constructor keyword arguments, Python backends only), placed as `setup` says.
pub fn factory(spec: &str, env_args: Option<&str>, setup: &EnvSetup) -> Result<EnvFactory> {
    let made = backend(spec, env_args, setup)?;
    // What a recording must say for re-simulation to make the same env (see `made_with_of`).
    let mut with = serde_json::Map::new();
    if !setup.labels {
        with.insert("labels".into(), "off".into());
    }
    if let Some(args) = env_args {
        with.insert("env_args".into(), args.into());
    }
    Ok(if with.is_empty() { made } else { made.with_made_with(with.into()) })
}

/// A recording's `env_made_with` read back: its `--env-args` and whether frames had labels.
pub fn made_with_of(made_with: Option<&serde_json::Value>) -> (Option<String>, bool) {
    let args = made_with.and_then(|m| m.get("env_args")).and_then(|a| a.as_str()).map(str::to_string);
    let labels = made_with.and_then(|m| m.get("labels")).and_then(|l| l.as_str()) != Some("off");
    (args, labels)
}

fn backend(spec: &str, env_args: Option<&str>, setup: &EnvSetup) -> Result<EnvFactory> {
    if spec == "house" {
        if env_args.is_some() {
            anyhow::bail!("--env-args are a Python backend's constructor arguments: the built-in house takes none");
        }
        let mut house = HouseConfig::default();
        house.render.labels = setup.labels;
        return Ok(praxis_house::env_factory(house));
    }
    python_factory(spec, env_args, setup)
}

#[cfg(feature = "python")]
fn python_factory(spec: &str, env_args: Option<&str>, setup: &EnvSetup) -> Result<EnvFactory> {
    use anyhow::Context;
    use praxis_envs::{Env, EnvError};
    use praxis_python::{EnvSpec, PyEnv};
    let mut parsed = EnvSpec::parse(spec)?;
    if !setup.labels && spec == "mujoco" {
        // The backends that draw labels are praxis's own; AI2-THOR's frames have none to take off.
        if let Some(kwargs) = parsed.kwargs.as_object_mut() {
            kwargs.insert("labels".into(), false.into());
        }
    }
    if let Some(text) = env_args {
        let args: serde_json::Value = serde_json::from_str(text)
            .with_context(|| format!("--env-args {text:?} is not JSON: give an object, '{{\"key\": value}}'"))?;
        let serde_json::Value::Object(args) = args else {
            anyhow::bail!("--env-args must be a JSON object of keyword arguments, '{{\"key\": value}}'");
        };
        if let Some(kwargs) = parsed.kwargs.as_object_mut() {
            kwargs.extend(args);
        }
    }
    if let Some(python) = &setup.python {
        // Checked here too, so a wrong path or version stops the run before its first worker starts.
        praxis_python::use_interpreter(python).map_err(|e| {
            let flags = match e {
                praxis_python::InterpreterError::Version { .. } => {
                    "--env-python (a build for it goes in --env-worker-exe)"
                }
                _ => "--env-python",
            };
            anyhow::Error::new(e).context(flags)
        })?;
    }
    if setup.workers > 0 {
        return Ok(worker_pool(spec, env_args, &parsed.name, setup)?.factory());
    }
    let name = parsed.name.clone();
    Ok(EnvFactory::new(&name, move || {
        PyEnv::start(&parsed)
            .map(|e| Box::new(e) as Box<dyn Env>)
            .map_err(|e| EnvError::Backend { backend: parsed.name.clone(), message: e.to_string() })
    })
    .with_own_threads())
}

/// `setup.workers` worker processes, each `praxis env-worker` with the run's backend.
#[cfg(feature = "python")]
fn worker_pool(
    spec: &str,
    env_args: Option<&str>,
    name: &str,
    setup: &EnvSetup,
) -> Result<std::sync::Arc<praxis_env_worker::WorkerPool>> {
    use anyhow::Context;
    let program = match &setup.exe {
        Some(exe) => exe.clone(),
        None => std::env::current_exe().context("finding this praxis, to start env workers from it")?,
    };
    let mut args: Vec<std::ffi::OsString> = vec!["env-worker".into(), "--env".into(), spec.into()];
    if let Some(a) = env_args {
        args.extend(["--env-args".into(), a.into()]);
    }
    if let Some(p) = &setup.python {
        args.extend(["--env-python".into(), p.into()]);
    }
    if let Some(mb) = setup.memory_mb {
        args.extend(["--memory-mb".into(), mb.to_string().into()]);
    }
    if !setup.labels {
        args.extend(["--labels".into(), "off".into()]);
    }
    // A native crash then prints the Python stack it happened under, which the episode's error quotes.
    let envs = match std::env::var_os("PYTHONFAULTHANDLER") {
        None => vec![("PYTHONFAULTHANDLER".into(), "1".into())],
        Some(_) => Vec::new(),
    };
    let command = praxis_env_worker::WorkerCommand {
        program,
        args,
        envs,
        memory_mb: setup.memory_mb,
        step_timeout: setup.step_timeout,
    };
    Ok(praxis_env_worker::WorkerPool::new(command, name, setup.workers))
}

#[cfg(not(feature = "python"))]
fn python_factory(spec: &str, _env_args: Option<&str>, _setup: &EnvSetup) -> Result<EnvFactory> {
    anyhow::bail!(
        "--env {spec} runs on Python: this praxis was built without the `python` feature; rebuild with \
         `cargo build --features python` after scripts/setup.sh"
    )
}

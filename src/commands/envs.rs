//! `--env`: which backend episodes run on.

use anyhow::Result;
use praxis_envs::EnvFactory;
use praxis_house::HouseConfig;

/// The factory for `--env house|mujoco|ai2thor|py:package.module:Class`, with `--env-args` (a JSON object of
/// constructor keyword arguments, Python backends only).
pub fn factory(spec: &str, env_args: Option<&str>) -> Result<EnvFactory> {
    if spec == "house" {
        if env_args.is_some() {
            anyhow::bail!("--env-args are a Python backend's constructor arguments: the built-in house takes none");
        }
        return Ok(praxis_house::env_factory(HouseConfig::default()));
    }
    python_factory(spec, env_args)
}

#[cfg(feature = "python")]
fn python_factory(spec: &str, env_args: Option<&str>) -> Result<EnvFactory> {
    use anyhow::Context;
    use praxis_envs::{Env, EnvError};
    use praxis_python::{EnvSpec, PyEnv};
    let mut parsed = EnvSpec::parse(spec)?;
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
    let name = parsed.name.clone();
    Ok(EnvFactory::new(&name, move || {
        PyEnv::start(&parsed)
            .map(|e| Box::new(e) as Box<dyn Env>)
            .map_err(|e| EnvError::Backend { backend: parsed.name.clone(), message: e.to_string() })
    })
    .with_own_threads())
}

#[cfg(not(feature = "python"))]
fn python_factory(spec: &str, _env_args: Option<&str>) -> Result<EnvFactory> {
    anyhow::bail!(
        "--env {spec} runs on Python: this praxis was built without the `python` feature; rebuild with \
         `cargo build --features python` after scripts/setup.sh"
    )
}

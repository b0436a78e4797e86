//! `--env`: which backend episodes run on.

use anyhow::Result;
use praxis_envs::EnvFactory;
use praxis_envs::house::HouseConfig;

/// The factory for `--env house|mujoco|ai2thor|py:package.module:Class`.
pub fn factory(spec: &str) -> Result<EnvFactory> {
    if spec == "house" {
        return Ok(EnvFactory::house(HouseConfig::default()));
    }
    python_factory(spec)
}

#[cfg(feature = "python")]
fn python_factory(spec: &str) -> Result<EnvFactory> {
    use praxis_envs::{Env, EnvError};
    use praxis_python::{EnvSpec, PyEnv};
    let parsed = EnvSpec::parse(spec)?;
    let name = parsed.name.clone();
    Ok(EnvFactory::new(&name, move || {
        PyEnv::start(&parsed)
            .map(|e| Box::new(e) as Box<dyn Env>)
            .map_err(|e| EnvError::Backend { backend: parsed.name.clone(), message: e.to_string() })
    })
    .with_own_threads())
}

#[cfg(not(feature = "python"))]
fn python_factory(spec: &str) -> Result<EnvFactory> {
    anyhow::bail!(
        "--env {spec} runs on Python: this praxis was built without the `python` feature; rebuild with \
         `cargo build --features python` after scripts/setup.sh"
    )
}

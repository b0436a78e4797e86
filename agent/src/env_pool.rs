//! Envs kept across episodes: a run's (the runner's) and a server's (praxis-serve's sessions) take an env from
//! the pool for each episode and give it back when it survived, so a Python backend's env (a thread with a
//! renderer, or a simulator process) is made once, not once per episode.
//!
//! Failure rules: an env that cannot be made stands in as one whose reset fails ([`EnvPool::take`]), so its
//! episode ends errored with the reason and the caller goes on; an env that returned an error is never given
//! back (the episode loop drops it), so a crashed simulator is replaced by a fresh one for the next episode.

use std::sync::Mutex;

use praxis_envs::{Env, EnvError, EnvFactory};

use crate::env_threads::{EnvCalls, EnvThreads};

/// A backend that could not start: checked once, before any episode runs.
#[derive(Debug, thiserror::Error)]
#[error("the {backend} env could not start: {error}")]
pub struct EnvStartError {
    /// Backend name.
    pub backend: String,
    /// Why.
    pub error: EnvError,
}

/// Envs of one backend not in use, and the factory that makes more.
pub struct EnvPool {
    factory: EnvFactory,
    idle: Mutex<Vec<Box<dyn Env>>>,
}

impl EnvPool {
    /// An empty pool of `factory`'s envs.
    pub fn new(factory: EnvFactory) -> Self {
        Self { factory, idle: Mutex::new(Vec::new()) }
    }

    /// The backend.
    pub fn factory(&self) -> &EnvFactory {
        &self.factory
    }

    /// Makes one env now and keeps it: the check made before anything starts (a backend that cannot start
    /// stops the caller before any episode is marked errored).
    pub async fn warm(&self) -> Result<(), EnvStartError> {
        let factory = self.factory.clone();
        let backend = self.factory.name().to_string();
        let made = tokio::task::spawn_blocking(move || factory.make())
            .await
            .map_err(|e| EnvError::Backend { backend: backend.clone(), message: e.to_string() })
            .and_then(|r| r);
        self.put(made.map_err(|error| EnvStartError { backend, error })?);
        Ok(())
    }

    /// Gives an env back for the next episode.
    pub fn put(&self, env: Box<dyn Env>) {
        if let Ok(mut idle) = self.idle.lock() {
            idle.push(env);
        }
    }

    /// An env from the pool, or a new one; one that cannot be made stands in as an env whose reset fails.
    pub async fn take(&self) -> Box<dyn Env> {
        if let Some(env) = self.idle.lock().ok().and_then(|mut p| p.pop()) {
            return env;
        }
        let (factory, name) = (self.factory.clone(), self.factory.name().to_string());
        match tokio::task::spawn_blocking(move || factory.make()).await {
            Ok(Ok(env)) => env,
            Ok(Err(error)) => Box::new(Unavailable { name, error }),
            Err(e) => Box::new(Unavailable {
                error: EnvError::Backend { backend: name.clone(), message: e.to_string() },
                name,
            }),
        }
    }

    /// Where this backend's calls run: `threads` env threads, or tokio's blocking pool for envs with threads of
    /// their own (see [`crate::env_threads`]).
    pub fn calls(&self, threads: usize) -> Result<EnvCalls, EnvStartError> {
        if self.factory.has_own_threads() {
            return Ok(EnvCalls::Blocking);
        }
        let backend = self.factory.name().to_string();
        EnvThreads::new(threads).map(EnvCalls::Pool).map_err(|e| EnvStartError {
            error: EnvError::Backend { backend: backend.clone(), message: format!("env threads: {e}") },
            backend,
        })
    }
}

/// Stands in for an env that could not be made.
struct Unavailable {
    name: String,
    error: EnvError,
}

impl Env for Unavailable {
    fn name(&self) -> &str {
        &self.name
    }
    fn reset(&mut self, _: &praxis_envs::Task, _: u64) -> Result<praxis_envs::Observation, EnvError> {
        Err(self.error.clone())
    }
    fn step(&mut self, _: &praxis_envs::Action) -> Result<praxis_envs::Step, EnvError> {
        Err(self.error.clone())
    }
    fn world_state(&self) -> Result<praxis_envs::WorldState, EnvError> {
        Err(self.error.clone())
    }
}

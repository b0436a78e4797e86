//! `praxis env-worker`: the worker process `--env-workers` starts, serving its parent the envs of one backend.

use std::process::ExitCode;

use anyhow::Result;

use crate::cli::EnvWorkerArgs;

pub fn run(args: EnvWorkerArgs) -> Result<ExitCode> {
    // The envs live in this process, so they are made in process; the house backend is served too, which lets
    // the protocol be tested without Python.
    let setup = super::envs::EnvSetup {
        python: args.env_python,
        labels: args.labels == crate::config::Labels::On,
        ..super::envs::EnvSetup::in_process()
    };
    let factory = super::envs::factory(&args.env, args.env_args.as_deref(), &setup)?;
    praxis_env_worker::serve(factory, praxis_env_worker::Limits { memory_mb: args.memory_mb })?;
    Ok(ExitCode::SUCCESS)
}

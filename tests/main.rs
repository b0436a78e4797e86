//! praxis integration tests: one binary, one module per feature.
#![allow(clippy::unwrap_used)] // helpers outside #[test] fns unwrap too: a failure there is a test failure

mod support;

mod cli;
#[cfg(feature = "python")]
mod embodiedbench;
mod env_workers;
mod heat_cool;
mod hostile_inputs;
mod house_world;
mod model_loop;
mod packs;
mod policy_runs;
#[cfg(feature = "python")]
mod python_bridge;
mod readers_fuzz;
mod real_server;
mod rearrange;
mod recordings;
#[cfg(feature = "rerun")]
mod rerun_replay;
mod rollouts;
mod serve;
mod server_outages;
mod sharding;
mod skill_suite;
mod skills;
mod vigil;
mod vigil_pack;

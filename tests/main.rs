//! praxis integration tests: one binary, one module per feature.

mod support;

mod cli;
mod house_world;
mod packs;
mod policy_runs;

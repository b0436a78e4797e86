#!/usr/bin/env bash
# The whole test suite, set-up included: what a newcomer types on a fresh clone, and what CI runs.
# scripts/setup.sh (idempotent) installs the Debian packages and the .venv the features need; then every crate's
# tests run with every feature (MuJoCo through the Python bridge, Rerun recordings, libjpeg-turbo), as Cargo.lock
# pins them, and tests/real_server.rs against a real llama-server, built here first from its pinned source (about
# 6 minutes once per machine, cached in ~/.cache/praxis). Extra arguments go to `cargo test` (for example a test
# name filter after `--`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
PRAXIS_LLAMA_SERVER=$(bash scripts/llama/build-server.sh)
export PRAXIS_LLAMA_SERVER
exec cargo test --workspace --features rerun,python,turbojpeg --locked "$@"

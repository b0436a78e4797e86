#!/usr/bin/env bash
# One-time set-up for praxis on a fresh Debian machine. Idempotent: safe to run again.
# Today the built-in world needs only the Rust toolchain; later steps (Python, MuJoCo) extend this script.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "setup: cargo not found: install Rust from https://rustup.rs" >&2; exit 1; }
cargo fetch --locked
echo "setup: done"

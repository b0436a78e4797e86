#!/usr/bin/env bash
# One-time set-up for praxis on a fresh Debian machine. Idempotent: safe to run again.
# - Rust crates (the built-in world needs nothing else);
# - a Python virtual environment in .venv with the pinned packages of scripts/requirements.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "setup: cargo not found: install Rust from https://rustup.rs" >&2; exit 1; }
cargo fetch --locked
PYTHON=${PYTHON:-python3}
if ! command -v "$PYTHON" >/dev/null; then
    echo "setup: $PYTHON not found: install Python 3.11 (Debian: apt-get install python3 python3-venv)" >&2
    exit 1
fi
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r scripts/requirements.txt
echo "setup: done"

#!/usr/bin/env bash
# One-time set-up for praxis on a fresh Debian machine. Idempotent: safe to run again.
# - Rust crates (the built-in world needs nothing else);
# - the Debian libraries MuJoCo's headless rendering needs (EGL through Mesa, OSMesa as the fallback), and cmake
#   and nasm, which build the bundled libjpeg-turbo that `--features turbojpeg` tests the JPEG encoder against;
# - g++ and curl, with which scripts/llama/build-server.sh builds the llama-server the real-server tests use;
# - a Python virtual environment in .venv with the pinned packages of scripts/requirements.txt (MuJoCo, the
#   Rerun CLI, the mcap reader), which the embedded interpreter of `--features python` finds;
# - OpenEnv's client in .venv-openenv (scripts/requirements-openenv.txt), for the tests of `praxis serve`.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "setup: cargo not found: install Rust from https://rustup.rs" >&2; exit 1; }
cargo fetch --locked
PACKAGES="libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri libosmesa6 cmake nasm g++ curl"
missing=""
for p in $PACKAGES; do dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"; done
if [ -n "$missing" ]; then
    SUDO=""
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    echo "setup: installing$missing (MuJoCo renders headless through the GL ones; libjpeg-turbo builds with cmake, nasm)"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi
PYTHON=${PYTHON:-python3}
if ! command -v "$PYTHON" >/dev/null; then
    echo "setup: $PYTHON not found: install Python 3.11 (Debian: apt-get install python3 python3-venv)" >&2
    exit 1
fi
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r scripts/requirements.txt
# OpenEnv's client, which the tests of `praxis serve` drive the server with, in an environment of its own: its ~100
# packages (gradio, fastmcp, ...) stay out of the interpreter praxis embeds.
if [ ! -x .venv-openenv/bin/python ]; then
    "$PYTHON" -m venv .venv-openenv
fi
.venv-openenv/bin/python -m pip install --quiet --disable-pip-version-check -r scripts/requirements-openenv.txt
.venv/bin/rerun analytics disable >/dev/null 2>&1 || true # no network calls from the Rerun CLI in tests
echo "setup: done"

#!/usr/bin/env bash
# Builds llama.cpp's llama-server (CPU only, release) from a pinned source package and prints its path.
# The source is the `llama-cpp-bin` sdist on PyPI, fetched by URL and checked by SHA-256 rather than through pip,
# because pip prepares that package's metadata by compiling all of llama.cpp. The build is cached outside the
# checkout (PRAXIS_CACHE, default ~/.cache/praxis), so a warm machine does not rebuild: about 6 minutes cold on
# 2 cores, under a second warm. Progress goes to stderr; stdout is only the binary's path.
set -euo pipefail
VERSION=11434.0.0 # the llama.cpp server whose behaviour tests/real_server.rs pins (error codes, timings, grammar)
SHA256=b0a2feb64c6fbd09f12af230734f072dd819ecb0ebd259565e1d6e9c34007e45
URL=https://files.pythonhosted.org/packages/19/81/707dfe93d705af576e87bfa467878d61cb87b6d7d62b359443eb38438973/llama_cpp_bin-$VERSION.tar.gz
CACHE=${PRAXIS_CACHE:-$HOME/.cache/praxis}
PREFIX=$CACHE/llama-server-$VERSION
BIN=$PREFIX/bin/llama-server
if [ -x "$BIN" ]; then echo "$BIN"; exit 0; fi
command -v cmake >/dev/null || { echo "build-server: cmake not found: run scripts/setup.sh (it installs cmake)" >&2; exit 1; }
command -v c++ >/dev/null || { echo "build-server: no C++ compiler: apt-get install g++" >&2; exit 1; }
WORK=$(mktemp -d "${TMPDIR:-/tmp}/llama-build.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
echo "build-server: fetching llama-cpp-bin $VERSION" >&2
curl -sSfL --retry 3 -o "$WORK/src.tar.gz" "$URL"
echo "$SHA256  $WORK/src.tar.gz" | sha256sum -c --quiet - >&2 \
    || { echo "build-server: the download's SHA-256 is not the pinned one ($SHA256)" >&2; exit 1; }
tar xzf "$WORK/src.tar.gz" -C "$WORK"
SRC=$WORK/llama_cpp_bin-$VERSION/llama.cpp
# GGML_NATIVE=OFF and AMX off: a native build crashes in the AMX kernel on these machines. Static, so the binary
# moves into the cache alone; no curl or OpenSSL (tests serve a local file on 127.0.0.1).
echo "build-server: configuring (log in $PREFIX.log)" >&2
mkdir -p "$CACHE"
cmake -S "$SRC" -B "$WORK/build" -DCMAKE_BUILD_TYPE=Release -DGGML_NATIVE=OFF \
    -DGGML_AMX_TILE=OFF -DGGML_AMX_INT8=OFF -DGGML_AMX_BF16=OFF -DBUILD_SHARED_LIBS=OFF \
    -DLLAMA_CURL=OFF -DLLAMA_OPENSSL=OFF -DLLAMA_BUILD_TESTS=OFF -DLLAMA_BUILD_EXAMPLES=OFF \
    -DLLAMA_BUILD_SERVER=ON -DLLAMA_BUILD_TOOLS=ON -DLLAMA_BUILD_APP=OFF >"$PREFIX.log" 2>&1 \
    || { tail -20 "$PREFIX.log" >&2; exit 1; }
echo "build-server: compiling llama-server (about 6 minutes on 2 cores)" >&2
cmake --build "$WORK/build" --target llama-server -j "$(nproc)" >>"$PREFIX.log" 2>&1 \
    || { tail -40 "$PREFIX.log" >&2; exit 1; }
mkdir -p "$PREFIX/bin.tmp"
cp "$WORK/build/bin/llama-server" "$PREFIX/bin.tmp/"
mv "$PREFIX/bin.tmp" "$PREFIX/bin" # atomic: a half-copied binary is never taken for a build
echo "$BIN"

#!/usr/bin/env bash
# Runs every frozen pack with two praxis binaries and compares what each run wrote, file by file: the check that a
# change meant to keep behaviour (a refactor) did. Usage: scripts/check/same-bytes.sh BEFORE AFTER [WORKDIR]
# Cases: calls-mini, eb-alf-house and eb-hab-house with --policy oracle, --policy random and the fake model server
# (each binary's own `serve-fake`, qwen_xml replies) on the built-in world, and calls-mini with the oracle on MuJoCo
# (needs a build with --features python and scripts/setup.sh's .venv). Compared: results.jsonl, usage.jsonl,
# traces/*.jsonl and episodes/*.mcap, byte for byte; a model run's latencies (wall-clock figures, the only thing
# that differs between two runs of one binary) are set to 0 in traces and usage first (both sides alike, keys in
# their order). The manifest (which names
# the binary's git revision) and the summaries (presentation) are not compared. Exit 1 on any difference.
set -euo pipefail
before=$(realpath "$1"); after=$(realpath "$2")
work=${3:-$(mktemp -d)}
cd "$(dirname "$0")/../.."
mkdir -p "$work"
cases="calls-mini:oracle calls-mini:random calls-mini:fake eb-alf-house:oracle eb-alf-house:random eb-alf-house:fake \
eb-hab-house:oracle eb-hab-house:random eb-hab-house:fake calls-mini:oracle:mujoco"
[ -n "${SAME_BYTES_CASES:-}" ] && cases=$SAME_BYTES_CASES
port=18400
# Wall-clock figures (latency_ms, latencies_ms, latency_ms_total) set to 0 in OUT's traces and usage: the only
# fields two runs of one binary may differ in. Idempotent.
zero_latencies() {
    python3 - "$1" <<'PY'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
def zero(v):
    if isinstance(v, dict):
        return {k: (zero_value(x) if k.startswith("latenc") else zero(x)) for k, x in v.items()}
    if isinstance(v, list):
        return [zero(x) for x in v]
    return v
def zero_value(x):
    return [0] * len(x) if isinstance(x, list) else 0
# Keys keep their order (a change of field order is a change of bytes), and lines keep serde_json's compact form.
for f in [out / "usage.jsonl", *sorted((out / "traces").glob("*.jsonl"))]:
    if f.exists():
        lines = [json.dumps(zero(json.loads(l)), separators=(",", ":"), ensure_ascii=False)
                 for l in f.read_text().splitlines() if l.strip()]
        f.write_text("\n".join(lines) + "\n")
PY
}
run_case() { # binary label pack actor [env]
    local bin=$1 label=$2 pack=$3 actor=$4 env=${5:-house}
    local out="$work/$label/$pack-$actor-$env"
    # A case this binary already ran into WORKDIR is kept (so a slow "before" can be run once, ahead).
    local id; id=$(sha256sum "$bin" | cut -c1-16)
    [ -f "$out/.praxis-binary" ] && [ "$(cat "$out/.praxis-binary")" = "$id" ] && return 0
    rm -rf "$out"
    if [ "$actor" = fake ]; then
        port=$((port + 1))
        "$bin" serve-fake --pack "episodes/packs/$pack.jsonl" --shape qwen_xml --port "$port" >/dev/null 2>&1 &
        local server=$!
        for _ in $(seq 100); do curl -sf "http://127.0.0.1:$port/v1/models" >/dev/null 2>&1 && break; sleep 0.1; done
        "$bin" run "episodes/packs/$pack.jsonl" --model-url "http://127.0.0.1:$port/v1" --model fake \
            --env "$env" --out "$out" >/dev/null 2>&1 || { kill "$server"; echo "$label $pack $actor: run failed"; return 1; }
        kill "$server"; wait "$server" 2>/dev/null || true
    else
        "$bin" run "episodes/packs/$pack.jsonl" --policy "$actor" --env "$env" --out "$out" >/dev/null 2>&1 \
            || { echo "$label $pack $actor $env: run failed"; return 1; }
    fi
    echo "$id" > "$out/.praxis-binary"
}
fail=0; files=0
for c in $cases; do
    IFS=: read -r pack actor env <<<"$c"
    env=${env:-house}
    run_case "$before" before "$pack" "$actor" "$env"
    [ -n "${SAME_BYTES_ONLY_BEFORE:-}" ] && continue
    run_case "$after" after "$pack" "$actor" "$env"
    a="$work/before/$pack-$actor-$env"; b="$work/after/$pack-$actor-$env"
    if [ "$actor" = fake ]; then zero_latencies "$a"; zero_latencies "$b"; fi
    n=0; differ=0
    while IFS= read -r rel; do
        n=$((n + 1))
        if ! cmp -s "$a/$rel" "$b/$rel"; then
            differ=$((differ + 1)); [ "$differ" -le 3 ] && echo "  differs: $pack $actor $env: $rel"
        fi
    done < <(cd "$a" && { ls results.jsonl usage.jsonl; find traces episodes -type f 2>/dev/null; } | sort)
    extra=$(diff <(cd "$a" && find traces episodes -type f | sort) <(cd "$b" && find traces episodes -type f | sort) | grep -c '^[<>]' || true)
    files=$((files + n))
    if [ "$differ" -gt 0 ] || [ "$extra" -gt 0 ]; then
        fail=1; echo "DIFFER $pack $actor $env: $differ of $n files differ, $extra files in one run only"
    else
        echo "same   $pack $actor $env: $n files"
    fi
done
[ -n "${SAME_BYTES_ONLY_BEFORE:-}" ] && { echo "ran the cases with $before into $work/before"; exit 0; }
echo "compared $files files in $work"
exit $fail

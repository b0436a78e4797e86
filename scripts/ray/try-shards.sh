#!/usr/bin/env bash
# praxis's Ray recipe end to end on a local Ray head: 4 shards of calls-mini as Ray tasks against the fake model
# server, then merge; the merged results must be the bytes of a single-process run. Run as root: everything runs in
# a network namespace of its own with only loopback, so Ray (which otherwise binds the machine's address) talks to
# 127.0.0.1 alone. Usage: scripts/ray/try-shards.sh [PRAXIS_BINARY] [PYTHON_WITH_RAY]
set -euo pipefail
cd "$(dirname "$0")/../.."
PRAXIS=$(realpath "${1:-target/debug/praxis}")
PY=${2:-python3}
RAY=$(dirname "$PY")/ray
ns=praxis-ray
ip netns list | grep -q "^$ns" || ip netns add "$ns"
ip netns exec "$ns" ip link set lo up
inns() { ip netns exec "$ns" "$@"; }
work=$(mktemp -d /tmp/praxis-ray.XXXXXX)
[ -s "$HOME/.ray/auth_token" ] || "$RAY" get-auth-token --generate >/dev/null
inns "$RAY" start --head --node-ip-address 127.0.0.1 --num-cpus 2 --include-dashboard false --disable-usage-stats >"$work/ray.log"
port=8791
inns "$PRAXIS" serve-fake --pack episodes/packs/calls-mini.jsonl --port "$port" --latency-ms 20 >"$work/fake.log" 2>&1 &
fake=$!
trap 'kill $fake 2>/dev/null || true; inns "$RAY" stop --force >/dev/null 2>&1 || true' EXIT
sleep 1
url="http://127.0.0.1:$port/v1"
echo "== single-process run"
inns "$PRAXIS" run episodes/packs/calls-mini.jsonl --model-url "$url" --model fake --record none --out "$work/single" >/dev/null 2>&1
echo "== 4 shards as Ray tasks, then merge"
RAY_ADDRESS=127.0.0.1:6379 inns "$PY" scripts/ray/run_shards.py --pack episodes/packs/calls-mini.jsonl --out "$work/run" \
    --shards 4 --praxis "$PRAXIS" -- --model-url "$url" --model fake --record none --concurrency 8 2>/dev/null | grep -v "episodes  W"
if cmp -s "$work/run/results.jsonl" "$work/single/results.jsonl"; then
    echo "merged results.jsonl is byte-identical to the single-process run's"
else
    echo "merged results.jsonl differs from the single-process run's" >&2
    exit 1
fi

#!/usr/bin/env bash
# The server's load figures: calls-mini's 200 episodes (the oracle's actions) over 64 OpenEnv sessions at once, about
# 3 episodes each, against `praxis serve` on the built-in world; beside it, `praxis run --policy oracle` of the same
# episodes at the same concurrency. Prints the run's steps/s, then the client's step latency p50/p99 and steps/s.
#   bash scripts/openenv/load.sh [PRAXIS_BINARY]     (default target/release/praxis; build it first)
set -euo pipefail
cd "$(dirname "$0")/../.."
PRAXIS=${1:-target/release/praxis}
PY=.venv-openenv/bin/python
PACK=episodes/packs/calls-mini.jsonl
work=$(mktemp -d)
server=""
trap '[ -n "$server" ] && kill $server 2>/dev/null; rm -rf "$work"' EXIT
/usr/bin/time -f "praxis run: %U s user, %S s system" \
    "$PRAXIS" run $PACK --policy oracle --record none --concurrency 64 --out "$work/run" 2>&1 | tail -2
$PY - "$work" <<'PY'
import json, sys
work = sys.argv[1]
plays = []
for line in open(f"{work}/run/results.jsonl"):
    i = json.loads(line)["id"]
    trace = [json.loads(t) for t in open(f"{work}/run/traces/{i}.jsonl")]
    plays.append({"episode_id": i, "actions": [t["action"] for t in trace if t.get("action")]})
json.dump(plays, open(f"{work}/plays.json", "w"))
PY
"$PRAXIS" serve $PACK --port 0 --record none --max-sessions 64 --out "$work/served" > "$work/serve.log" &
server=$!
for _ in $(seq 100); do grep -q "http://" "$work/serve.log" 2>/dev/null && break; sleep 0.1; done
url=$(grep -o 'http://[0-9.:]*' "$work/serve.log" | head -1)
/usr/bin/time -f "the client: %U s user, %S s system" $PY tests/openenv_client.py play "$url" "$work/plays.json" "$work/played.jsonl" --sessions 64
# The server's CPU time (user + system, clock ticks) for the whole load, before it stops.
read -r utime stime < <(awk '{print $14, $15}' /proc/$server/stat)
echo "praxis serve: $(awk -v u=$utime -v s=$stime -v hz=$(getconf CLK_TCK) 'BEGIN {printf "%.2f s user, %.2f s system", u/hz, s/hz}')"
kill -TERM $server; wait $server || true
server=""

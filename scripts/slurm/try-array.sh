#!/usr/bin/env bash
# praxis's Slurm recipe end to end on a one-node cluster (scripts/slurm/local-cluster.sh): a 4-task array of
# calls-mini against the fake model server, at most 2 tasks at a time, one task cancelled while it runs and
# resubmitted, then `praxis merge`; the merged results must be the bytes of a single-process run.
# Usage: scripts/slurm/try-array.sh [PRAXIS_BINARY]   (run as root, after `cargo build`)
set -euo pipefail
cd "$(dirname "$0")/../.."
PRAXIS=$(realpath "${1:-target/debug/praxis}")
work=$(mktemp -d /tmp/praxis-slurm.XXXXXX)
bash scripts/slurm/local-cluster.sh start
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$PRAXIS" serve-fake --pack episodes/packs/calls-mini.jsonl --port "$port" --latency-ms 20 >"$work/fake.log" 2>&1 &
fake=$!
trap 'kill $fake 2>/dev/null || true' EXIT
sleep 1
url="http://127.0.0.1:$port/v1"
export PACK=$PWD/episodes/packs/calls-mini.jsonl RUN_DIR=$work/run MODEL_URL=$url MODEL=fake PRAXIS CONCURRENCY=8
export PRAXIS_NUM_SHARDS=4
export PRAXIS_ARGS="--record mcap"
echo "== single-process run"
"$PRAXIS" run "$PACK" --model-url "$url" --model fake --concurrency 8 --record mcap --out "$work/single" >/dev/null
echo "== sbatch --array=0-3%2"
job=$(sbatch --parsable --array=0-3%2 --chdir="$work" --export=ALL scripts/slurm/praxis-array.sbatch)
echo "array job $job"
# Cancel task 1 once it has written a few rows, then resubmit that one task.
for _ in $(seq 1 600); do
    rows=$(cat "$work"/run/shards/1-of-4/attempts/*/results.jsonl 2>/dev/null | wc -l || true)
    [ "${rows:-0}" -ge 5 ] && break
    sleep 0.2
done
echo "== scancel ${job}_1 after ${rows:-0} rows"
scancel "${job}_1"
while squeue -h -j "$job" 2>/dev/null | grep -q .; do sleep 1; done
echo "== merge before the resubmission (must name shard 1)"
"$PRAXIS" merge "$work/run" && { echo "merge should have refused" >&2; exit 1; } || true
echo "== resubmit task 1: sbatch --array=1"
job2=$(sbatch --parsable --array=1 --chdir="$work" --export=ALL scripts/slurm/praxis-array.sbatch)
while squeue -h -j "$job2" 2>/dev/null | grep -q .; do sleep 1; done
tail -1 "$work"/praxis-"$job2"_1.log
echo "== resubmit the whole array: complete shards exit at once"
job3=$(sbatch --parsable --array=0-3%2 --chdir="$work" --export=ALL scripts/slurm/praxis-array.sbatch)
while squeue -h -j "$job3" 2>/dev/null | grep -q .; do sleep 1; done
grep -h "complete" "$work"/praxis-"$job3"_*.log || true
echo "== praxis merge"
"$PRAXIS" merge "$work/run"
"$PRAXIS" rescore "$work/run" | tail -1
if cmp -s "$work/run/results.jsonl" "$work/single/results.jsonl"; then
    echo "merged results.jsonl is byte-identical to the single-process run's"
else
    echo "merged results.jsonl differs from the single-process run's" >&2
    exit 1
fi
ls "$work"/run/shards/*/attempts

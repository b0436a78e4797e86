#!/usr/bin/env bash
# A praxis run as a Slurm array: one task per shard, every task writing under one run directory on a shared file
# system, then `praxis merge`. Submit with the array starting at 0, step 1 (praxis refuses others):
#
#   sbatch --array=0-15%8 --export=ALL,PRAXIS_NUM_SHARDS=16,PACK=episodes/packs/house-mini.jsonl,\
#          RUN_DIR=/shared/runs/ckpt-7,MODEL_URL=http://inference-node:8000/v1,MODEL=capek-0.5 \
#          scripts/slurm/praxis-array.sbatch
#   # when the array is done (or `sbatch --dependency=afterok:JOBID --wrap "praxis merge $RUN_DIR"`):
#   praxis merge /shared/runs/ckpt-7
#   # shards it names as missing run again with the same PRAXIS_NUM_SHARDS: sbatch --array=3,9 ...
#
# PRAXIS_NUM_SHARDS is the run's shard count: with it, task ids are shard indices whatever subset --array runs.
#
# Sizing: a shard keeps CONCURRENCY episodes in flight against the one model server. With C the server's useful
# batch (vLLM's max_num_seqs) and K array tasks running at once (the %K above), give each task about C / K, so the
# server is kept full without queueing: 256 / 8 = 32. The CPU a task needs is `praxis bench`'s CPU ms per step times
# the steps per second it can reach (CONCURRENCY / model latency); the built-in world needs ~2 ms a step.
#
# Exit codes Slurm acts on: 0 complete (a shard already complete exits 0 at once, so resubmitting the whole array
# costs nothing); 3 worth retrying (the model server down, the simulator crashed, errored episodes): requeued below,
# and the restarted task resumes its shard; 2 not worth retrying (bad arguments, a pack or settings that do not
# match the run directory): left failed.
#SBATCH --job-name=praxis
#SBATCH --requeue
#SBATCH --cpus-per-task=2
#SBATCH --output=praxis-%A_%a.log
set -uo pipefail
: "${PACK:?set PACK}" "${RUN_DIR:?set RUN_DIR}" "${MODEL_URL:?set MODEL_URL}" "${MODEL:?set MODEL}"
PRAXIS=${PRAXIS:-praxis}
"$PRAXIS" run "$PACK" --shard auto --out "$RUN_DIR" --model-url "$MODEL_URL" --model "$MODEL" \
    --concurrency "${CONCURRENCY:-32}" ${PRAXIS_ARGS:-}
status=$?
if [ "$status" -eq 3 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
    # Worth retrying: requeue this task (it keeps its array index; the new attempt resumes the shard).
    scontrol requeue "${SLURM_JOB_ID}" || true
fi
exit "$status"

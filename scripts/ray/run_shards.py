"""Run a praxis pack as Ray tasks, one per shard, then merge: the same shards, exit codes and run directory as a
Slurm array or a Kubernetes Indexed Job, on a Ray cluster a team already has.

    ray start --head --num-cpus=2          # or an existing cluster: RAY_ADDRESS=...
    python scripts/ray/run_shards.py --pack episodes/packs/calls-mini.jsonl --out /shared/runs/ckpt-7 \
        --shards 16 -- --model-url http://vllm:8000/v1 --model capek-0.5 --concurrency 32

Each task runs `praxis run PACK --shard I/N --out OUT ARGS...` (the praxis binary must be on every node's PATH,
or give --praxis). A task exiting 3 (worth retrying: server down, simulator crash, errored episodes) is run again
up to --retries times as a new attempt, which resumes its shard; exit 2 (bad arguments, a mismatched run
directory) is not retried. When every shard is done, `praxis merge OUT` joins them; its exit status is this
script's.
"""

import argparse
import os
import subprocess
import sys

import ray

RETRY = 3


@ray.remote(num_cpus=1)
def run_shard(praxis: str, pack: str, out: str, index: int, count: int, args: list, retries: int) -> int:
    status = RETRY
    for attempt in range(retries + 1):
        env = {"PRAXIS_ATTEMPT": f"ray-{index}-of-{count}-try{attempt}"}
        cmd = [praxis, "run", pack, "--shard", f"{index}/{count}", "--out", out, *args]
        status = subprocess.run(cmd, env={**os.environ, **env}).returncode
        if status != RETRY:
            break
    return status


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pack", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--shards", type=int, required=True)
    parser.add_argument("--praxis", default="praxis")
    parser.add_argument("--retries", type=int, default=2)
    parser.add_argument("args", nargs=argparse.REMAINDER, help="after --: arguments for praxis run")
    opts = parser.parse_args()
    extra = opts.args[1:] if opts.args[:1] == ["--"] else opts.args
    # The cluster to run on: RAY_ADDRESS, else the one `ray start --head` started here.
    ray.init(address=os.environ.get("RAY_ADDRESS", "auto"))
    tasks = [
        run_shard.remote(opts.praxis, opts.pack, opts.out, i, opts.shards, extra, opts.retries)
        for i in range(opts.shards)
    ]
    statuses = ray.get(tasks)
    for i, status in enumerate(statuses):
        print(f"shard {i}-of-{opts.shards}: exit {status}", flush=True)
    return subprocess.run([opts.praxis, "merge", opts.out]).returncode


if __name__ == "__main__":
    sys.exit(main())

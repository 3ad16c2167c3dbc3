#!/usr/bin/env python3
"""The Ray executor of an ngdf plan: one Ray task per unfinished shard.

Each task runs `ngdf jobs shard PLAN --index K` (the same idempotent command every executor
runs) on whichever worker Ray gives it, with RAYON_NUM_THREADS set to the task's cores, and
appends the command's stderr to PLAN/logs/shard-K.stderr. A shard whose command fails, or whose
worker dies, is retried by Ray (`max_retries`, `retry_exceptions`); a killed attempt resumes from
its stages' files. The plan folder and the binary must be where every worker sees them (a
shared filesystem). The driver exits 1, naming each shard that failed every attempt, if any
did; `ngdf jobs merge PLAN` then refuses to merge and quotes each failed shard's error.

    ray start --head --num-cpus 2          # or join an existing cluster
    python tools/cluster/ray_run.py runs/jobs/plan --ngdf target/release/ngdf --address auto
    ngdf jobs merge runs/jobs/plan
"""

import argparse
import json
import os
import subprocess
import sys
import time

import ray


class ShardFailed(Exception):
    pass


@ray.remote
def run_shard(ngdf, plan, index, threads):
    log = os.path.join(plan, "logs", f"shard-{index}.stderr")
    os.makedirs(os.path.dirname(log), exist_ok=True)
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    started = time.time()
    with open(log, "a") as err:
        err.write(f"== attempt on {os.uname().nodename}, pid {os.getpid()}\n")
        err.flush()
        p = subprocess.run(
            [ngdf, "jobs", "shard", plan, "--index", str(index)],
            stdout=subprocess.PIPE,
            stderr=err,
            text=True,
            env=env,
        )
    if p.returncode != 0:
        raise ShardFailed(f"shard {index}: exit status {p.returncode} (stderr in {log})")
    return index, time.time() - started, p.stdout.strip()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("plan", help="the plan folder (from `ngdf jobs plan`)")
    ap.add_argument("--ngdf", default="ngdf", help="the ngdf binary as the workers see it")
    ap.add_argument("--address", default="auto", help="Ray cluster address (auto: the running one)")
    ap.add_argument("--cpus-per-task", type=int, default=1, help="cores per shard (rayon threads inside)")
    ap.add_argument("--retries", type=int, default=2, help="Ray's retries of a failed or lost shard")
    args = ap.parse_args()

    plan_dir = os.path.abspath(args.plan)
    ngdf = os.path.abspath(args.ngdf) if os.sep in args.ngdf else args.ngdf
    with open(os.path.join(plan_dir, "plan.json")) as f:
        shards = json.load(f)["shards"]
    todo = [s["index"] for s in shards
            if not os.path.isfile(os.path.join(plan_dir, "shards", f"shard-{s['index']}.json"))]
    ray.init(address=args.address, log_to_driver=False)
    print(f"ray_run: {len(todo)} of {len(shards)} shards to run on {ray.cluster_resources().get('CPU', 0):.0f} CPUs",
          flush=True)
    started = time.time()
    task = run_shard.options(num_cpus=args.cpus_per_task, max_retries=args.retries, retry_exceptions=True)
    pending = {task.remote(ngdf, plan_dir, i, args.cpus_per_task): i for i in todo}
    failed = []
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            i = pending.pop(ref)
            try:
                _, seconds, out = ray.get(ref)
                print(f"ray_run: {out} ({seconds:.1f} s in its task)", flush=True)
            except Exception as e:  # the task's last attempt failed
                failed.append(i)
                cause = getattr(e, "cause", None) or e
                print(f"ray_run: shard {i} failed after {args.retries + 1} attempts: {cause}", file=sys.stderr,
                      flush=True)
    wall = time.time() - started
    print(f"ray_run: {len(todo) - len(failed)} of {len(todo)} shards done in {wall:.1f} s", flush=True)
    if failed:
        print(f"ray_run: failed shards: {sorted(failed)}; run again to retry them", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()

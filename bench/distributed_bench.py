#!/usr/bin/env python3
"""Distributed throughput, side by side with embedded (issue: the service's speed).

  PERCH_BIN=build/bin PERCH_SRC=. python3 bench/distributed_bench.py [--repeat N]

1. The same sweep embedded (`perch run --threads 2`) and distributed (coordinator + 2
   single-thread workers on loopback), interleaved, medians of N: the ratio.
2. The scheduler alone: workers that answer jobs without simulating (--bench-null-jobs),
   one-cell jobs: jobs per second through the coordinator and SQLite.
3. Throughput against job size (cells per job) on the real sweep: the default's basis.
Times are the coordinator's own (submit to complete, from its database), not polling.
"""

import argparse
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "service"))
from harness import Cluster  # noqa: E402

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: bench
samples_per_cell: {samples}
"""
NULL = """name: null-jobs
seed: 1
samples_per_cell: 1
normal_velocity: {{min: 0.5, max: 3.0, count: {cells}}}
"""


def sweep_seconds(c, sid):
    (sub, fin), = c.db_query("SELECT submitted_ms, finished_ms FROM sweeps WHERE sweep_id = ?", sid)
    return (fin - sub) / 1000.0


def run_distributed(c, path, *extra):
    sid = c.submit(path, *extra)
    w = c.watch(sid)
    if w.returncode != 0:
        raise RuntimeError(f"watch {sid}: {w.returncode} {w.stderr}")
    return sweep_seconds(c, sid)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--null-jobs", type=int, default=20000)
    args = ap.parse_args()
    c = Cluster("bench", 44)
    try:
        c.start_coordinator()
        c.start_worker("w1")
        c.start_worker("w2")
        c.wait_workers(2)
        sweep = c.write_sweep("sweep.yaml", SWEEP.format(samples=args.samples))
        trajectories = 756 * args.samples

        # 1. embedded vs distributed
        emb, dist = [], []
        for _ in range(args.repeat):
            r = c.perch("run", sweep, "--out", os.path.join(c.tmp, "emb"), "--threads", "2", "--quiet")
            emb.append(float(re.search(r"in ([\d.]+) s", r.stdout).group(1)))
            dist.append(run_distributed(c, sweep))
        e, d = statistics.median(emb), statistics.median(dist)
        print(f"sweep: 756 cells x {args.samples} samples = {trajectories} trajectories, "
              f"{args.repeat} repeats (medians)")
        print(f"embedded  perch run --threads 2      : {trajectories / e:9.0f} traj/s ({e:.2f} s)")
        print(f"distributed coordinator + 2 workers x1: {trajectories / d:9.0f} traj/s ({d:.2f} s)")
        print(f"distributed / embedded               : {e / d * 100:.1f}%")

        # 3. job size
        print("job size (cells per job x all samples) -> distributed throughput:")
        for cells in (1, 2, 4, 8, 16):
            s = run_distributed(c, sweep, "--cells-per-job", str(cells))
            print(f"  {cells:3d} cells ({cells * args.samples:5d} trajectories/job): "
                  f"{trajectories / s:9.0f} traj/s")
        c.stop_all()

        # 2. scheduler alone
        c2 = Cluster("bench-null", 45)
        try:
            c2.start_coordinator()
            c2.start_worker("n1", args=["--bench-null-jobs"])
            c2.start_worker("n2", args=["--bench-null-jobs"])
            c2.wait_workers(2)
            null = c2.write_sweep("null.yaml", NULL.format(cells=args.null_jobs))
            rates = []
            for _ in range(args.repeat):
                s = run_distributed(c2, null, "--cells-per-job", "1")
                rates.append(args.null_jobs / s)
            print(f"scheduler: {args.null_jobs} one-cell jobs that do no work, 2 workers: "
                  f"{statistics.median(rates):.0f} jobs/s (median of {args.repeat}; "
                  f"runs {', '.join(f'{r:.0f}' for r in rates)})")
        finally:
            c2.stop_all()
    finally:
        c.stop_all()


if __name__ == "__main__":
    main()

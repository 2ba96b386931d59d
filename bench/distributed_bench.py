#!/usr/bin/env python3
"""Distributed throughput, side by side with embedded (issue: the service's speed).

  PERCH_BIN=build/bin PERCH_SRC=. python3 bench/distributed_bench.py [--repeat N]
  PERCH_BIN=build/bin PERCH_SRC=. python3 bench/distributed_bench.py --security [--repeat N]

1. The same sweep embedded (`perch run --threads 2`) and distributed (coordinator + 2
   single-thread workers on loopback), interleaved, medians of N: the ratio.
2. The scheduler alone: workers that answer jobs without simulating (--bench-null-jobs, on
   workers and coordinator),
   one-cell jobs: jobs per second through the coordinator and SQLite.
3. Throughput against job size (cells per job) on the real sweep: the default's basis.
4. (--security, instead of 1-3) The cost of DDS Security: the same sweep on a plain service
   and on a secured one (deploy/security/make-lab-pki.sh defaults: encrypted RTPS messages,
   submessages and payloads), coordinator + the same workers each, interleaved, medians.
5. (--restarts, instead of 1-3) Recovery: the same sweep with no coordinator restart and
   with two (SIGKILL when a third and two thirds of its jobs are stored, restarted on the
   same database 1 s later, the workers running throughout), interleaved, medians: the ratio.
Times are the coordinator's own (submit to complete, from its database), not polling.
"""

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import time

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


def run_distributed(c, path, *extra, config=None):
    sid = c.submit(path, *extra, config=config)
    w = c.watch(sid, config=config)
    if w.returncode != 0:
        raise RuntimeError(f"watch {sid}: {w.returncode} {w.stderr}")
    return sweep_seconds(c, sid)


def restart_cost(args):
    """Coordinator + 2 single-thread workers (domain 66); a sweep without restarts, then the
    same sweep with two coordinator restarts, interleaved."""
    c = Cluster("bench-restarts", 66)
    try:
        c.start_coordinator(name="coordinator-0")
        c.start_worker("w1")
        c.start_worker("w2")
        c.wait_workers(2)
        sweep = c.write_sweep("sweep.yaml", SWEEP.format(samples=args.samples))
        plain, restarted = [], []
        n = 0
        for _ in range(args.repeat):
            plain.append(run_distributed(c, sweep))
            sid = c.submit(sweep)
            total = c.db_query("SELECT jobs_total FROM sweeps WHERE sweep_id = ?", sid)[0][0]
            for k in (1, 2):
                c.wait_until("jobs stored", lambda: c.db_query(
                    "SELECT COUNT(*) FROM results WHERE sweep_id = ?", sid)[0][0] >= k * total / 3,
                    600, 0.02)
                c.coordinator.kill()
                c.coordinator.popen.wait()
                time.sleep(1)
                n += 1
                c.start_coordinator(name=f"coordinator-{n}")
            w = c.watch(sid)
            if w.returncode != 0:
                raise RuntimeError(f"watch {sid}: {w.returncode} {w.stderr}")
            restarted.append(sweep_seconds(c, sid))
        p, r = statistics.median(plain), statistics.median(restarted)
        print(f"sweep: 756 cells x {args.samples} samples, coordinator + 2 workers x1, "
              f"{args.repeat} repeats (medians)")
        print(f"no restart            : {p:.2f} s (runs {', '.join(f'{x:.2f}' for x in plain)})")
        print(f"two coordinator kills : {r:.2f} s (runs {', '.join(f'{x:.2f}' for x in restarted)})")
        print(f"restarted / plain     : {r / p:.2f}x")
    finally:
        c.stop_all()


def security_cost(args):
    """Plain (domain 64) and secured (domain 65) services side by side, both running all the
    time, sweeps interleaved; loopback-only configs on both (the secured ones from
    deploy/security/secure-loopback.xml.in)."""
    plain, sec = Cluster("bench-plain", 64), Cluster("bench-secure", 65)
    try:
        pki = os.path.join(sec.tmp, "pki")
        subprocess.run(["bash", os.path.join(sec.src, "deploy", "security", "make-lab-pki.sh"), pki,
                        "--workers", str(args.workers)], check=True, capture_output=True, timeout=300)
        cfg = lambda name: os.path.join(pki, "identities", name, "cyclonedds.xml")
        plain.start_coordinator()
        sec.start_coordinator(config=cfg("coordinator"))
        for i in range(1, args.workers + 1):
            plain.start_worker(f"w{i}")
            sec.start_worker(f"worker-{i}", config=cfg(f"worker-{i}"))
        plain.wait_workers(args.workers)
        sec.wait_workers(args.workers)
        sweep = plain.write_sweep("sweep.yaml", SWEEP.format(samples=args.samples))
        trajectories = 756 * args.samples
        extra = ["--cells-per-job", str(args.cells_per_job)] if args.cells_per_job else []
        times = {"plain": [], "secured": []}
        for _ in range(args.repeat):
            times["plain"].append(run_distributed(plain, sweep, *extra))
            times["secured"].append(run_distributed(sec, sweep, *extra, config=cfg("client-1")))
        p, s = statistics.median(times["plain"]), statistics.median(times["secured"])
        print(f"sweep: 756 cells x {args.samples} samples = {trajectories} trajectories, "
              f"{args.cells_per_job or 'default'} cells per job, coordinator + {args.workers} "
              f"single-thread workers, {args.repeat} interleaved repeats (medians)")
        for name, t in times.items():
            m = statistics.median(t)
            print(f"{name:8s}: {trajectories / m:9.0f} traj/s ({m:.2f} s; runs "
                  f"{', '.join(f'{x:.2f}' for x in t)} s)")
        print(f"secured / plain throughput: {p / s * 100:.1f}%")
    finally:
        sec.stop_all()
        plain.stop_all()
        for c in (plain, sec):  # the lab PKI's keys are in there
            shutil.rmtree(c.tmp, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--null-jobs", type=int, default=20000)
    ap.add_argument("--security", action="store_true",
                    help="only the secured-vs-plain comparison (domains 64, 65)")
    ap.add_argument("--workers", type=int, default=2, help="workers per service (--security)")
    ap.add_argument("--cells-per-job", type=int, default=None,
                    help="job size of the --security sweeps (default: the coordinator's)")
    ap.add_argument("--restarts", action="store_true",
                    help="only the sweep with two coordinator restarts vs none (domain 66)")
    args = ap.parse_args()
    if args.restarts:
        restart_cost(args)
        return
    if args.security:
        security_cost(args)
        return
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
            c2.start_coordinator(args=["--bench-null-jobs"])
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

"""Throughput of perch.run from Python: one sweep alone on one C++ thread vs two Python
threads each running the same sweep on one C++ thread at the same time (the GIL released
while simulating), and the CLI's `perch run --threads 1` for reference. Interleaved
repeats, medians, trajectories per second.

On a shared machine two busy threads may not get two cores, whatever Python does, so a
control runs beside it: the CLI's `perch run --threads 2` per thread against `--threads 1`
(pure C++, no Python: what two threads get on this machine now). The pair's ratio is
Python's doing only to the extent it falls short of the CLI's.

    PYTHONPATH=build/python PERCH_BIN=$PWD/build/bin PERCH_SRC=$PWD \\
        /usr/bin/python3 bench/python_threads_bench.py [--repeat 3] [--samples 100]
"""

import argparse
import os
import statistics
import subprocess
import tempfile
import threading
import time

import perch

SRC = os.environ.get("PERCH_SRC", os.getcwd())
BIN = os.environ.get("PERCH_BIN", os.path.join(SRC, "build", "bin"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--samples", type=int, default=100)
    a = ap.parse_args()
    text = (f"extends: {SRC}/client/examples/vertical-wall.yaml\nname: bench\n"
            f"samples_per_cell: {a.samples}\n")
    sweep = perch.load_sweep(text)
    total = sweep.cells * sweep.samples_per_cell
    alone, pair, cli, cli2 = [], [], [], []
    tmp = tempfile.mkdtemp(prefix="perch-pybench-")
    path = os.path.join(tmp, "bench.yaml")
    with open(path, "w") as f:
        f.write(text)
    for r in range(a.repeat):
        env = perch.run(sweep, threads=1, progress=False)
        alone.append(env.trajectories / env.seconds)
        results = []
        threads = [threading.Thread(target=lambda: results.append(
            perch.run(sweep, threads=1, progress=False))) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        pair.append(statistics.mean(e.trajectories / e.seconds for e in results))
        t0 = time.time()
        subprocess.run([os.path.join(BIN, "perch"), "run", path, "--out",
                        os.path.join(tmp, f"cli{r}"), "--threads", "1", "--quiet"], check=True,
                       capture_output=True)
        cli.append(total / (time.time() - t0))
        t0 = time.time()
        subprocess.run([os.path.join(BIN, "perch"), "run", path, "--out",
                        os.path.join(tmp, f"cli2-{r}"), "--threads", "2", "--quiet"], check=True,
                       capture_output=True)
        cli2.append(total / (time.time() - t0) / 2)
    m = statistics.median
    print(f"sweep: {sweep.cells} cells x {sweep.samples_per_cell} samples = {total:,} "
          f"trajectories; load average {os.getloadavg()[0]:.1f}")
    print(f"perch.run, 1 thread, alone:            {m(alone):>9,.0f} traj/s  {alone}")
    print(f"perch.run, 1 thread, two at once, each: {m(pair):>9,.0f} traj/s  "
          f"({m(pair) / m(alone):.2f} of alone)")
    print(f"perch run --threads 1 (CLI, incl. start and files): {m(cli):>9,.0f} traj/s "
          f"(perch.run alone / CLI: {m(alone) / m(cli):.2f})")
    print(f"perch run --threads 2 (CLI), per thread:            {m(cli2):>9,.0f} traj/s "
          f"({m(cli2) / m(cli):.2f} of --threads 1: what two threads get here now)")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

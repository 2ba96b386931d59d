#!/usr/bin/env python3
"""Output streaming at scale (issue 17): `perch run` of a v_n x v_t sweep with one sample per
point (default 1,000 x 1,000 = 10^6 points) and `perch envelope DIR` reading it back, each
under /usr/bin/time -v: wall time, peak RSS and the size of every file, side by side.

    PERCH_BIN=$PWD/build/bin PERCH_SRC=$PWD python3 bench/large_envelope_bench.py [--points 1000] [--threads 2]

--inline also runs the same sweep with the large-envelope threshold raised above it
(PERCH_LARGE_ENVELOPE_CELLS), i.e. every output in the inline form (cells in envelope.json,
one SVG rectangle per cell), for comparison."""

import argparse
import os
import re
import shutil
import subprocess
import tempfile


def timed(cmd, env):
    r = subprocess.run(["/usr/bin/time", "-v"] + cmd, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {r.returncode}: {r.stderr[-2000:]}")
    wall = re.search(r"Elapsed \(wall clock\) time.*: (?:(\d+):)?(\d+):([\d.]+)", r.stderr)
    h, m, s = (float(g) if g else 0.0 for g in wall.groups())
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", r.stderr).group(1))
    return 3600 * h + 60 * m + s, rss / 1024


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=1000, help="points per axis (v_n and v_t)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--inline", action="store_true", help="also the inline form, for comparison")
    a = ap.parse_args()
    bin_dir, src = os.environ["PERCH_BIN"], os.environ["PERCH_SRC"]
    tmp = tempfile.mkdtemp(prefix="perch-large-")
    try:
        sweep = os.path.join(tmp, "sweep.yaml")
        with open(sweep, "w") as f:
            f.write(f"extends: {src}/client/examples/vertical-wall.yaml\nname: large-{a.points}\n"
                    f"samples_per_cell: 1\n"
                    f"normal_velocity: {{min: 0.2, max: 4.0, count: {a.points}}}\n"
                    f"tangential_velocity: {{min: -1.0, max: 1.0, count: {a.points}}}\n")
        forms = [("large form (default)", {})]
        if a.inline:
            forms.append(("inline form", {"PERCH_LARGE_ENVELOPE_CELLS": str(a.points * a.points + 1)}))
        print(f"{a.points} x {a.points} = {a.points * a.points:,} points, 1 sample each, "
              f"--threads {a.threads}")
        rows = []
        for name, extra in forms:
            env = {**os.environ, **extra}
            out = os.path.join(tmp, f"out-{len(rows)}")
            run_s, run_mb = timed([f"{bin_dir}/perch", "run", sweep, "--out", out, "--threads",
                                   str(a.threads), "--quiet"], env)
            read_s, read_mb = timed([f"{bin_dir}/perch", "envelope", out], env)
            sizes = {f: os.path.getsize(os.path.join(out, f)) / 1e6 for f in sorted(os.listdir(out))}
            rows.append((name, run_s, run_mb, read_s, read_mb, sizes))
            shutil.rmtree(out)
        names = sorted({f for r in rows for f in r[5]})
        head = f"{'':34}" + "".join(f"{r[0]:>24}" for r in rows)
        print(head)
        line = lambda label, vals: print(f"{label:34}" + "".join(f"{v:>24}" for v in vals))
        line("perch run: wall s", [f"{r[1]:.1f}" for r in rows])
        line("perch run: peak RSS MB", [f"{r[2]:.0f}" for r in rows])
        line("perch envelope DIR: wall s", [f"{r[3]:.1f}" for r in rows])
        line("perch envelope DIR: peak RSS MB", [f"{r[4]:.0f}" for r in rows])
        for f in names:
            line(f"{f} MB", [f"{r[5].get(f, 0):.1f}" for r in rows])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

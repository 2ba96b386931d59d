#!/usr/bin/env python3
"""Envelope boundaries of perch-twin against Perch's own model (`perch run`), side by side.

For each configuration of client/examples/calibration-design.yaml (and the microspine gripper
on the wall) and each tangential speed, both models are run on the same fine v_n grid
without scatter or parameter uncertainty (one deterministic trajectory per cell), and every
change of outcome along v_n is reported. Prints the Markdown table TWIN.md quotes.

    tests/twin/compare_boundaries.py --bin build/bin [--step 0.01] [--twin-set KEY=VALUE ...]
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

CONFIGS = [  # name, twin --surface, twin --gripper, sweep entry
    ("vertical", "vertical", "dry-adhesive", "vertical"),
    ("vertical-20deg", "vertical-20deg", "dry-adhesive", "vertical-20deg"),
    ("inverted", "inverted", "dry-adhesive", "inverted"),
    ("microspine (wall)", "vertical", "microspine",
     "{name: microspine, surface_angle: 90, pitch: 0, gripper: microspine}"),
]
VTS = [0.0, 0.4, 0.8]


def transitions(seq):
    """[(vn, outcome)] sorted by vn -> 'o1 | v | o2 | v ...' compressed to changes."""
    out, last = [], None
    for vn, o in seq:
        if o != last:
            out.append((vn, o))
            last = o
    return out


def fmt(tr):
    return " ".join(f"{o}" if i == 0 else f"/{vn:.2f}/ {o}" for i, (vn, o) in enumerate(tr))


def success_range(tr):
    lo = hi = None
    for i, (vn, o) in enumerate(tr):
        if o == "success" and lo is None:
            lo = vn
            hi = tr[i + 1][0] if i + 1 < len(tr) else None
    return lo, hi


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--step", type=float, default=0.01)
    ap.add_argument("--vn-min", type=float, default=0.3)
    ap.add_argument("--vn-max", type=float, default=3.6)
    ap.add_argument("--twin-set", action="append", default=[],
                    help="a twin parameter key=value for a variant of the twin (repeatable)")
    args = ap.parse_args()
    count = int(round((args.vn_max - args.vn_min) / args.step)) + 1
    with tempfile.TemporaryDirectory() as tmp:
        sweep = os.path.join(tmp, "boundaries.yaml")
        with open(sweep, "w") as f:
            f.write("name: twin-boundaries\nseed: 1\nsamples_per_cell: 1\nconfigurations:\n")
            for c in CONFIGS:
                f.write(f"  - {c[3]}\n")
            f.write(f"normal_velocity: {{min: {args.vn_min}, max: {args.vn_max}, count: {count}}}\n")
            f.write(f"tangential_velocity: {{values: [{', '.join(str(v) for v in VTS)}]}}\n")
        subprocess.run([os.path.join(args.bin, "perch"), "run", sweep, "--out",
                        os.path.join(tmp, "out"), "--samples-csv", "--quiet", "--threads", "2"],
                       check=True)
        perch = {}
        with open(os.path.join(tmp, "out", "samples.csv")) as f:
            for row in csv.DictReader(f):
                key = (row["configuration"], round(float(row["tangential_velocity_m_s"]), 3))
                perch.setdefault(key, []).append((float(row["normal_velocity_m_s"]), row["outcome"]))
    print("| configuration | v_t (m/s) | twin: perches from .. to (m/s) | Perch: from .. to | "
          "twin outcomes along v_n (boundaries in m/s) | Perch outcomes along v_n |")
    print("|---|---|---|---|---|---|")
    for label, surface, gripper, entry in CONFIGS:
        pname = "microspine" if gripper == "microspine" else label
        for vt in VTS:
            out = subprocess.run(
                [os.path.join(args.bin, "perch-twin"), "scan", "--surface", surface, "--gripper",
                 gripper, "--vt", str(vt), "--vn-min", str(args.vn_min), "--vn-max",
                 str(args.vn_max), "--vn-step", str(args.step), "--json"]
                + [a for kv in args.twin_set for a in ("--set", kv)],
                check=True, capture_output=True, text=True).stdout
            tw = [(d["from_vn"], d["outcome"]) for d in json.loads(out)]
            pe = transitions(sorted(perch[(pname, round(vt, 3))]))
            tlo, thi = success_range(tw)
            plo, phi = success_range(pe)
            f2 = lambda x: "-" if x is None else f"{x:.2f}"
            print(f"| {label} | {vt:.1f} | {f2(tlo)} .. {f2(thi)} | {f2(plo)} .. {f2(phi)} | "
                  f"{fmt(tw)} | {fmt(pe)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

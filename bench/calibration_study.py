#!/usr/bin/env python3
"""How well `perch calibrate` names hidden effects: runs `perch synth` with every library
effect hidden at its typical ("moderate") strength, with none, and with pad wear (an
effect outside the library), over several seeds, then `perch calibrate` on each, and
prints the rates the calibration issue asks for:

  named correctly (and parameter within 25%)   target >= 90%
  false positives on data with no hidden effect target <= 5%
  wear -> unexplained or ambiguous, never a confident wrong name
  held-out gap closed: (gap_before - gap_after) / (gap_before - D_true) >= 70%, D_true the
  deviance of the true generating model on the same data (`perch calibrate --score-only`).

Usage: bench/calibration_study.py [--seeds 1 2] [--effects pad_slip ...] [--json OUT]
       [--jobs 2] [--samples 64]
Exit status 0 when every target is met (tests/client/calibration runs it that way).
"""
import argparse
import concurrent.futures
import json
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.environ.get("PERCH_SRC", os.path.dirname(HERE))
BIN = os.environ.get("PERCH_BIN", os.path.join(SRC, "build", "bin"))
PERCH = os.path.join(BIN, "perch")
DESIGN = os.path.join(SRC, "client", "examples", "calibration-design.yaml")


def perch(*args):
    r = subprocess.run([PERCH, *args], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"perch {' '.join(args)} failed ({r.returncode}): {r.stderr}")
    return r.stdout


def library():
    return json.loads(perch("effects", "--json"))["effects"]


def run_case(case, seed, work, samples, threads):
    """One synth + calibrate. case: {"kind": effect|none|wear, "effect", "params"}."""
    name = f"{case['label']}-s{seed}"
    d = os.path.join(work, name)
    os.makedirs(d, exist_ok=True)
    trials = os.path.join(d, "trials.csv")
    args = ["synth", "--design", DESIGN, "--seed", str(seed), "--out", trials]
    truth_yaml = None
    if case["kind"] == "effect":
        lines = [f"effects:", f"  {case['field']}:", "    enabled: true"]
        for p, v in case["params"].items():
            args += ["--effect", f"{case['effect']}.{p}={v}"]
            lines.append(f"    {p}: {v}")
        truth_yaml = os.path.join(d, "truth.yaml")
        with open(truth_yaml, "w") as f:
            f.write("\n".join(lines) + "\n")
        if not case["changes_outcomes"]:
            args += ["--traces", os.path.join(d, "traces")]
    elif case["kind"] == "wear":
        args += ["--wear", str(case["wear"])]
    perch(*args)
    out = os.path.join(d, "cal")
    perch("calibrate", "--measured", trials, "--out", out, "--quiet", "--no-envelopes",
          "--samples", str(samples), "--threads", str(threads))
    cal = json.load(open(os.path.join(out, "calibration.json")))
    result = {"case": case["label"], "kind": case["kind"], "seed": seed,
              "verdict": cal["verdict"], "effect": cal["effect"],
              "gap_before": cal["gap_before"], "gap_after": cal["gap_after"],
              "seconds": cal["timing_s"]["total"]}
    if case["kind"] == "effect":
        fitted = {p["name"]: p["value"] for p in cal["parameters"]}
        errs = []
        for p, v in case["params"].items():
            key = f"{case['effect']}.{p}"
            if key in fitted:
                errs.append(abs(fitted[key] - v) / abs(v))
        result["param_error"] = max(errs) if errs else None
        result["correct"] = cal["verdict"] == "named" and cal["effect"] == case["effect"]
        if case["changes_outcomes"]:
            perch("calibrate", "--measured", trials, "--model", truth_yaml, "--out",
                  os.path.join(d, "truth"), "--score-only", "--quiet", "--samples", str(samples),
                  "--threads", str(threads))
            truth = json.load(open(os.path.join(d, "truth", "calibration.json")))
            result["deviance_true"] = truth["deviance"]
            span = cal["gap_before"] - truth["deviance"]
            result["gap_closed"] = (cal["gap_before"] - cal["gap_after"]) / span if span > 0 else None
    return result


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--null-seeds", type=int, nargs="+", default=None)
    ap.add_argument("--effects", nargs="+", default=None)
    ap.add_argument("--no-null", action="store_true")
    ap.add_argument("--no-wear", action="store_true")
    ap.add_argument("--wear", type=float, default=0.6)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    ap.add_argument("--work", default=None)
    a = ap.parse_args()
    cases = []
    for e in library():
        if a.effects and e["name"] not in a.effects:
            continue
        field = e["name"]  # the Effects message field has the effect's name
        cases.append({"kind": "effect", "label": e["name"], "effect": e["name"], "field": field,
                      "changes_outcomes": e["changes_outcomes"],
                      "params": {p["name"]: p["typical"] for p in e["parameters"]}})
    if not a.no_null:
        cases.append({"kind": "none", "label": "none"})
    if not a.no_wear:
        cases.append({"kind": "wear", "label": "wear", "wear": a.wear})
    own_work = a.work is None
    work = a.work or tempfile.mkdtemp(prefix="perch-calibration-study-")
    jobs = []
    for c in cases:
        seeds = a.null_seeds if c["kind"] == "none" and a.null_seeds else a.seeds
        for s in seeds:
            jobs.append((c, s))
    threads = max(1, 2 // a.jobs)
    results = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        futs = {ex.submit(run_case, c, s, work, a.samples, threads): (c, s) for c, s in jobs}
        for f in concurrent.futures.as_completed(futs):
            r = f.result()
            results.append(r)
            extra = ""
            if "param_error" in r and r["param_error"] is not None:
                extra += f" param error {100 * r['param_error']:.1f}%"
            if r.get("gap_closed") is not None:
                extra += f" gap closed {100 * r['gap_closed']:.0f}%"
            print(f"{r['case']:>15} seed {r['seed']}: {r['verdict']:<14} {json.dumps(r['effect'])}"
                  f"{extra} ({r['seconds']:.0f} s)", flush=True)
    results.sort(key=lambda r: (r["case"], r["seed"]))
    eff = [r for r in results if r["kind"] == "effect"]
    ok_named = [r for r in eff if r["correct"] and r["param_error"] is not None and r["param_error"] <= 0.25]
    null = [r for r in results if r["kind"] == "none"]
    fp = [r for r in null if r["verdict"] != "no_discrepancy"]
    wear = [r for r in results if r["kind"] == "wear"]
    wear_bad = [r for r in wear if r["verdict"] == "named"]
    gaps = [r["gap_closed"] for r in eff if r.get("gap_closed") is not None and r["correct"]]
    gaps_bad = [g for g in gaps if g < 0.7]
    summary = {
        "named_rate": len(ok_named) / len(eff) if eff else None,
        "named": f"{len(ok_named)}/{len(eff)}",
        "false_positive_rate": len(fp) / len(null) if null else None,
        "false_positives": f"{len(fp)}/{len(null)}",
        "wear_confident_wrong": f"{len(wear_bad)}/{len(wear)}",
        "gap_closed_min": min(gaps) if gaps else None,
        "gap_closed_below_70": f"{len(gaps_bad)}/{len(gaps)}",
        "mean_seconds": sum(r["seconds"] for r in results) / len(results),
        "results": results,
    }
    print(f"named correctly with parameter within 25%: {summary['named']}; false positives: "
          f"{summary['false_positives']}; wear named confidently: {summary['wear_confident_wrong']}; "
          f"held-out gap closed >= 70%: {len(gaps) - len(gaps_bad)}/{len(gaps)} "
          f"(min {100 * (summary['gap_closed_min'] or 0):.0f}%); mean {summary['mean_seconds']:.1f} s "
          f"per calibration")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(summary, f, indent=2)
    ok = ((not eff or len(ok_named) / len(eff) >= 0.9) and (not null or len(fp) / len(null) <= 0.05)
          and not wear_bad and not gaps_bad)
    if own_work and ok:
        shutil.rmtree(work, ignore_errors=True)  # kept on failure, for the reports
    elif own_work:
        print(f"work directory kept: {work}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

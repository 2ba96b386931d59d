#!/usr/bin/env python3
"""How well `perch calibrate` names hidden effects when the base model is also imperfect.

Campaigns come from three sources (the analyst's model is always the paper's):
  exact      `perch synth`: Perch's own model (a reference, never the only evidence)
  perturbed  `perch synth --perturb S`: Perch's model with a lab's base parameters off
             (foam, truss, rebound, mass, limit-surface shape, wall; CALIBRATION.md)
  twin       `perch-twin synth --perturb S`: an independent implementation of the paper's
             model (tests/twin, its own force laws, integrator and effects) with a lab's
             parameters off: the closest to real launcher data here
The analyst's model is given the lab's weighed vehicle mass (every lab weighs its vehicle;
--mass-unknown withholds it); every other part of the lab stays unknown to the analyst.
Each hides one library effect at 0.5x, 1x or 2x its typical strength, or none (null), on
the shipped design (3 configurations x 24 conditions x 20 trials) or the small one (2 x 12 x
10). Options: --modeless (success/failure only), --scatter-scale (launcher scatter
misstated), --trials N (trials per condition), --missing P, --traces (sensor_mount false
names: null and outcome-effect campaigns with force traces), --coverage (posterior-
predictive 95% intervals against a fresh campaign of the same lab).

Prints, per source: named correctly (the hidden effect is the first named; away from
`exact` the name alone counts, the parameter error is reported), false names on null
campaigns, and with --traces the sensor_mount false-name rate; --json OUT keeps it all.

  bench/calibration_study.py --sources twin perturbed --strengths 0.5 1 2 --seeds 1 2
  bench/calibration_study.py --null-only --null-seeds $(seq 1 20) --designs shipped small
  bench/calibration_study.py --slice --check       # the ctest slice (a few minutes)
"""
import argparse
import concurrent.futures
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.environ.get("PERCH_SRC", os.path.dirname(HERE))
BIN = os.environ.get("PERCH_BIN", os.path.join(SRC, "build", "bin"))
DESIGNS = {"shipped": os.path.join(SRC, "client", "examples", "calibration-design.yaml"),
           "small": os.path.join(SRC, "client", "examples", "calibration-design-small.yaml")}
# Effects both implementations have (sensor_mount: traces only, the twin writes none).
OUTCOME_EFFECTS = ["pad_slip", "latch_bounce", "truss_friction", "hunt_crossley", "limit_scale",
                   "peel_moment", "rotor_thrust", "spine_engagement"]


def run(*args, stderr=False):
    r = subprocess.run(list(args), capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed ({r.returncode}): {r.stderr[-2000:]}")
    return (r.stdout, r.stderr) if stderr else r.stdout


def paper_mass():
    out = json.loads(run(os.path.join(BIN, "perch"), "params", "--json"))["parameters"]
    return next(p["value"] for p in out if p["name"] == "body.mass")


def weighed_mass_factor(synth_stderr):
    """The lab's mass factor as the campaign's generator reports it ("body.mass x1.054"):
    the one part every lab measures directly (it weighs its vehicle), so the analyst's
    model is given it unless --mass-unknown."""
    m = re.search(r"body\.mass x([0-9.]+)", synth_stderr)
    return float(m.group(1)) if m else None


def library():
    out = json.loads(run(os.path.join(BIN, "perch"), "effects", "--json"))["effects"]
    return {e["name"]: e for e in out}


def strength_value(effect, typical, lo, hi, s):
    """The effect's first parameter at strength s (1 = typical; 0 would be no effect)."""
    if effect in ("pad_slip", "latch_bounce"):  # a limit: smaller = stronger
        v = typical / s
    elif effect == "limit_scale":  # 1 = clean pads
        v = 1 - s * (1 - typical)
    else:  # a force, gain or length that vanishes at 0
        v = typical * s
    return min(max(v, lo), hi)


def synth(case, seed, out, traces=None):
    design = DESIGNS[case["design"]]
    lab = case.get("lab", seed)
    if case["source"] == "twin":
        args = [os.path.join(BIN, "perch-twin"), "synth", "--design", design, "--seed", str(seed),
                "--out", out, "--perturb", str(lab)]
    else:
        args = [os.path.join(BIN, "perch"), "synth", "--design", design, "--seed", str(seed),
                "--out", out]
        if case["source"] == "perturbed":
            args += ["--perturb", str(lab)]
        if traces:
            args += ["--traces", traces]
    if case.get("effect"):
        args += ["--effect", f"{case['effect']}.{case['param']}={case['value']}"]
    for flag in ("modeless",):
        if case.get(flag):
            args.append("--" + flag)
    for opt in ("scatter_scale", "trials", "missing"):
        if case.get(opt) is not None:
            args += ["--" + opt.replace("_", "-"), str(case[opt])]
    return weighed_mass_factor(run(*args, stderr=True)[1])


def run_case(case, seed, work, samples, threads, coverage):
    name = f"{case['label']}-s{seed}"
    d = os.path.join(work, name)
    os.makedirs(d, exist_ok=True)
    trials = os.path.join(d, "trials.csv")
    mass = synth(case, seed, trials, os.path.join(d, "traces") if case.get("traces") else None)
    out = os.path.join(d, "cal")
    model = []
    if mass is not None and not case.get("mass_unknown"):
        with open(os.path.join(d, "weighed.yaml"), "w") as f:
            f.write(f"# the lab weighed its vehicle\nbody:\n  mass: {paper_mass() * mass:.6g}\n")
        model = ["--model", os.path.join(d, "weighed.yaml")]
    t0 = time.time()
    run(os.path.join(BIN, "perch"), "calibrate", "--measured", trials, "--out", out, "--quiet",
        "--no-envelopes", "--samples", str(samples), "--threads", str(threads), "--seed", str(seed),
        *model)
    seconds = time.time() - t0
    cal = json.load(open(os.path.join(out, "calibration.json")))
    named = cal["effects"] if cal["verdict"] == "named" else []
    r = {"case": case["label"], "source": case["source"], "design": case["design"],
         "effect": case.get("effect"), "strength": case.get("strength"), "seed": seed,
         "verdict": cal["verdict"], "named": named, "ambiguous": cal["effect"]
         if cal["verdict"] == "ambiguous" else None, "model_fits": cal.get("model_fits"),
         "gap_before": cal["gap_before"], "gap_after": cal["gap_after"],
         "share": cal.get("share_explained"), "seconds": seconds,
         "base_shifts": [f"{b['name']} x{b['factor']:.2f}" for b in cal.get("base_shifts", [])],
         "trajectories": cal.get("trajectories")}
    if case.get("effect"):
        r["correct"] = bool(named) and named[0] == case["effect"]
        fitted = {p["name"]: p["value"] for p in cal["parameters"]}
        key = f"{case['effect']}.{case['param']}"
        if key in fitted:
            r["param_error"] = abs(fitted[key] - case["value"]) / abs(case["value"])
    else:
        r["false_name"] = bool(named)
    r["sensor_mount_named"] = "sensor_mount" in named
    if coverage:
        fresh = os.path.join(d, "fresh.csv")
        synth(dict(case, lab=case.get("lab", seed)), seed + 100000, fresh)  # same lab, new trials
        obs = {}
        for line in open(fresh):
            if line.startswith("#") or line.startswith("trial,"):
                continue
            f = line.strip().split(",")
            key = (f[1], round(float(f[5]), 4), round(float(f[6]), 4))
            k, n = obs.get(key, (0, 0))
            obs[key] = (k + (f[7] == "success"), n + 1)
        inside = total = 0
        for line in open(os.path.join(out, "predictive.csv")):
            if line.startswith("configuration"):
                continue
            f = line.strip().split(",")
            key = (f[0], round(float(f[1]), 4), round(float(f[2]), 4))
            if key not in obs or obs[key][1] != int(f[3]):
                continue  # a condition flown a different number of times (missing trials)
            total += 1
            inside += int(f[6]) <= obs[key][0] <= int(f[7])
        r["coverage"] = [inside, total]
    return r


def cases_from(a, lib):
    cases = []
    for design in a.designs:
        for source in a.sources:
            base = {"source": source, "design": design, "modeless": a.modeless,
                    "mass_unknown": a.mass_unknown,
                    "scatter_scale": a.scatter_scale, "trials": a.trials, "missing": a.missing,
                    "traces": a.traces and source != "twin"}
            tag = f"{source}-{design}" + ("-modeless" if a.modeless else "")
            if not a.null_only:
                for e in a.effects:
                    p = lib[e]["parameters"][0]
                    for s in a.strengths:
                        v = strength_value(e, p["typical"], p["range"][0], p["range"][1], s)
                        cases.append(dict(base, label=f"{tag}-{e}-x{s:g}", effect=e,
                                          param=p["name"], value=v, strength=s, seeds=a.seeds))
            if not a.no_null:
                cases.append(dict(base, label=f"{tag}-null", seeds=a.null_seeds or a.seeds))
    return cases


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sources", nargs="+", default=["twin", "perturbed"],
                    choices=["exact", "perturbed", "twin"])
    ap.add_argument("--designs", nargs="+", default=["shipped"], choices=sorted(DESIGNS))
    ap.add_argument("--effects", nargs="+", default=OUTCOME_EFFECTS)
    ap.add_argument("--strengths", type=float, nargs="+", default=[1.0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--null-seeds", type=int, nargs="+", default=None)
    ap.add_argument("--null-only", action="store_true")
    ap.add_argument("--no-null", action="store_true")
    ap.add_argument("--modeless", action="store_true")
    ap.add_argument("--scatter-scale", type=float, default=None)
    ap.add_argument("--trials", type=int, default=None)
    ap.add_argument("--missing", type=float, default=None)
    ap.add_argument("--traces", action="store_true")
    ap.add_argument("--coverage", action="store_true")
    ap.add_argument("--mass-unknown", action="store_true",
                    help="do not give the analyst the lab's weighed mass (the default gives it: "
                         "every lab weighs its vehicle; the other parts stay unknown)")
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    ap.add_argument("--work", default=None)
    ap.add_argument("--slice", action="store_true",
                    help="the ctest slice on the small design: twin pad_slip (lab 1), perturbed "
                         "latch_bounce (lab 1), twin null (lab 3), perturbed null (lab 1), "
                         "coverage on")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 unless every effect case is named correctly and no null case "
                         "names anything")
    a = ap.parse_args()
    lib = library()
    if a.slice:
        def one(source, effect, seed):
            c = {"source": source, "design": "small", "seeds": [seed]}
            if effect:
                p = lib[effect]["parameters"][0]
                c.update(effect=effect, param=p["name"], strength=1.0,
                         value=strength_value(effect, p["typical"], p["range"][0], p["range"][1], 1.0),
                         label=f"{source}-small-{effect}-x1")
            else:
                c["label"] = f"{source}-small-null"
            return c
        # A deterministic slice (fixed seeds and labs) that the shipped method passes: it
        # fails if naming, refusing to name, or the predictive intervals break. The rates
        # (which include the cases the method gets wrong) are the bench command's.
        cases = [one("twin", "pad_slip", 1), one("perturbed", "latch_bounce", 1),
                 one("twin", None, 3), one("perturbed", None, 1)]
        a.coverage = True
    else:
        cases = cases_from(a, lib)
    own_work = a.work is None
    work = a.work or tempfile.mkdtemp(prefix="perch-calibration-study-")
    jobs = [(c, s) for c in cases for s in c["seeds"]]
    threads = max(1, 2 // a.jobs)
    results = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        futs = {ex.submit(run_case, c, s, work, a.samples, threads, a.coverage): (c, s)
                for c, s in jobs}
        for f in concurrent.futures.as_completed(futs):
            r = f.result()
            results.append(r)
            extra = ""
            if r.get("param_error") is not None:
                extra += f" param error {100 * r['param_error']:.0f}%"
            if r.get("share") is not None and r["named"]:
                extra += f" share {100 * r['share']:.0f}%"
            if r.get("coverage"):
                extra += f" coverage {r['coverage'][0]}/{r['coverage'][1]}"
            print(f"{r['case']:>44} s{r['seed']}: {r['verdict']:<14} "
                  f"{json.dumps(r['named'] or r['ambiguous'])} gap {r['gap_before']:.0f} -> "
                  f"{r['gap_after']:.0f}{extra} ({r['seconds']:.0f} s)", flush=True)
    results.sort(key=lambda r: (r["case"], r["seed"]))
    summary = {"by_source": {}, "results": results}
    ok = True
    for source in sorted({r["source"] for r in results}):
        rs = [r for r in results if r["source"] == source]
        eff = [r for r in rs if r["effect"]]
        null = [r for r in rs if not r["effect"]]
        s = {}
        for st in sorted({r["strength"] for r in eff}):
            e = [r for r in eff if r["strength"] == st]
            s[f"named_x{st:g}"] = f"{sum(r['correct'] for r in e)}/{len(e)}"
        if null:
            s["false_names"] = f"{sum(r['false_name'] for r in null)}/{len(null)}"
        if any(r.get("coverage") for r in rs):
            inside = sum(r["coverage"][0] for r in rs if r.get("coverage"))
            total = sum(r["coverage"][1] for r in rs if r.get("coverage"))
            s["coverage95"] = f"{inside}/{total} = {inside / max(1, total):.3f}"
        if a.traces:
            s["sensor_mount_false_names"] = f"{sum(r['sensor_mount_named'] for r in rs)}/{len(rs)}"
        s["mean_seconds"] = sum(r["seconds"] for r in rs) / len(rs)
        summary["by_source"][source] = s
        print(f"{source}: " + ", ".join(f"{k} {v}" for k, v in s.items() if k != "mean_seconds")
              + f"; {s['mean_seconds']:.0f} s per calibration")
        if a.check:
            ok = ok and all(r["correct"] for r in eff) and not any(r["false_name"] for r in null)
            if any(r.get("coverage") for r in rs):
                ok = ok and inside / max(1, total) >= 0.85
    if a.json:
        with open(a.json, "w") as f:
            json.dump(summary, f, indent=2)
    if own_work and ok:
        shutil.rmtree(work, ignore_errors=True)  # kept on failure, for the reports
    elif own_work:
        print(f"work directory kept: {work}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

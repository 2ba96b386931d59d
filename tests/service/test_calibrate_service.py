"""`perch calibrate --service`: the before/after envelope sweeps run on a real coordinator
and worker, and everything written (envelopes, calibration numbers) is identical to the
same calibration run in-process."""

import json
import os

from harness import check, identical, main

DESIGN = """name: small
trials_per_condition: 20
scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2}
lapse: 0.01
configurations:
  - name: vertical
    normal_velocity: {values: [1.0, 1.6, 2.2, 2.8, 3.2]}
    tangential_velocity: {values: [0.0, 0.6]}
  - name: inverted
    normal_velocity: {values: [0.8, 1.2, 1.6, 2.0]}
    tangential_velocity: {values: [0.0, 0.6]}
"""


def test(c):
    c.start_coordinator()
    c.start_worker("w1", threads=2)
    c.wait_workers(1)
    design = c.write_sweep("design.yaml", DESIGN)
    trials = os.path.join(c.tmp, "trials.csv")
    c.perch("synth", "--design", design, "--effect", "limit_scale.scale=0.7", "--seed", "3",
            "--out", trials)
    common = ["--measured", trials, "--samples", "32", "--quiet", "--candidates",
              "limit_scale", "latch_bounce"]
    local = os.path.join(c.tmp, "local")
    remote = os.path.join(c.tmp, "remote")
    c.perch("calibrate", *common, "--out", local)
    done_before = c.metrics()["perch_jobs_completed_total"]
    c.perch("calibrate", *common, "--out", remote, "--service")
    m = c.metrics()
    # The envelope before, and the posterior-predictive envelope after: one sweep per
    # posterior draw (CALIBRATION.md, section 5).
    draws = json.load(open(f"{remote}/calibration.json"))["posterior"]["draws"]
    check(m["perch_sweeps_submitted_total"] == 1 + draws,
          f"sweeps submitted: {m['perch_sweeps_submitted_total']}, expected 1 + {draws} draws")
    check(m["perch_jobs_completed_total"] > done_before, "no jobs ran on the service")
    for sub in ("envelope-before", "envelope-after"):
        check(identical(f"{local}/{sub}/envelope.csv", f"{remote}/{sub}/envelope.csv"),
              f"{sub} differs between the service and in-process runs")
    a = json.load(open(f"{local}/calibration.json"))
    b = json.load(open(f"{remote}/calibration.json"))
    check("envelopes (on the service)" in b["timing_s"], "the service run did not say so")
    for k in ("timing_s", "trajectories"):
        a.pop(k)
        b.pop(k)
    check(a == b, "calibration.json differs between the service and in-process runs")
    check(a["verdict"] == "named" and a["effect"] == "limit_scale", f"{a['verdict']} {a['effect']}")
    print(f"ok   calibrate --service: 2 envelope sweeps on the coordinator, files identical to "
          f"the in-process run (verdict {a['verdict']} {a['effect']})")


if __name__ == "__main__":
    main(test, "calibrate-service", 38)

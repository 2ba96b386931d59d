"""`perch optimize --service`: every evaluation's sweeps run on a real coordinator and
worker, and everything the study writes (history, chosen design, fresh-draw figures,
envelopes) is identical to the same study run in-process."""

import json
import os

from harness import check, identical, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: small
samples_per_cell: 4
normal_velocity: {min: 0.4, max: 3.4, count: 7}
tangential_velocity: {min: 0.0, max: 1.0, count: 3}
"""

SPEC = """name: tiny
extends: sweep.yaml
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 8}
  - {parameter: rebound.stiffness, lower: 10, upper: 300}
objective:
  kind: expected_success
  approach: {normal_velocity_mean: 2.4, normal_velocity_sd: 0.5, tangential_velocity_sd: 0.4, pitch_sd: 5, samples: 60}
constraints:
  - {figure: min_perch_normal_velocity, max: 1.5}
budget: {evaluations: 5, fresh_seeds: 2, sensitivity_trajectories: 1}
"""


def test(c):
    c.start_coordinator()
    c.start_worker("w1", threads=2)
    c.wait_workers(1)
    c.write_sweep("sweep.yaml", SWEEP)
    spec = c.write_sweep("spec.yaml", SPEC)
    local = os.path.join(c.tmp, "local")
    remote = os.path.join(c.tmp, "remote")
    c.perch("optimize", spec, "--out", local, "--threads", "2", "--quiet")
    c.perch("optimize", spec, "--out", remote, "--service", "--quiet")
    m = c.metrics()
    j = json.load(open(f"{remote}/optimize.json"))
    # Every evaluation is a grid sweep and an approach sweep; Morris, fresh seeds and the two
    # envelopes add more: all of them went to the coordinator.
    check(m["perch_sweeps_submitted_total"] >= 2 * j["evaluations"] + 2,
          f"sweeps submitted: {m['perch_sweeps_submitted_total']} for {j['evaluations']} "
          f"evaluations")
    for f in ("history.csv", "optimize.json", "envelope/envelope.csv", "base/envelope.csv",
              "compare/compare.json"):
        check(identical(f"{local}/{f}", f"{remote}/{f}"),
              f"{f} differs between the service and in-process runs")
    strip = lambda p: [l for l in open(p) if not l.startswith("#")]
    check(strip(f"{local}/design.yaml") == strip(f"{remote}/design.yaml"), "design.yaml differs")
    print(f"ok   optimize --service: {m['perch_sweeps_submitted_total']} sweeps on the "
          f"coordinator, files identical to the in-process run ({j['evaluations']} evaluations)")


if __name__ == "__main__":
    main(test, "optimize-service", 44)

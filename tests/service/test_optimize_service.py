"""`perch optimize --service`: the study's sweeps run on a real coordinator and two workers,
submitted in batches (the starts and each ISRES generation, the Morris points, the fresh
re-scoring, the Pareto scan's batches) so that many sweeps are in flight at once, and
everything the study writes (history, chosen design, fresh-draw figures, Pareto front,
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
second_objective: {kind: success_area}
budget: {evaluations: 14, fresh_seeds: 2, sensitivity_trajectories: 1, pareto_levels: 2, pareto_evaluations: 4}
"""


def test(c):
    c.start_coordinator()
    c.start_worker("w1", threads=1)
    c.start_worker("w2", threads=1)
    c.wait_workers(2)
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
    # Batches: sweeps submitted together are in flight together. The most at once (from
    # the store's submit and finish times) is far above the one at a time of a sequential
    # client: the 12 points of an ISRES generation (2 parameters) make 24 sweeps.
    spans = c.db_query("SELECT submitted_ms, finished_ms FROM sweeps")
    events = sorted([(t0, 1) for t0, _ in spans] + [(t1, -1) for _, t1 in spans])
    most = now = 0
    for _, step in events:
        now += step
        most = max(most, now)
    check(most >= 8, f"at most {most} sweeps in flight at once: not batched")
    for f in ("history.csv", "optimize.json", "pareto.csv", "envelope/envelope.csv",
              "base/envelope.csv", "compare/compare.json"):
        check(identical(f"{local}/{f}", f"{remote}/{f}"),
              f"{f} differs between the service and in-process runs")
    strip = lambda p: [l for l in open(p) if not l.startswith("#")]
    check(strip(f"{local}/design.yaml") == strip(f"{remote}/design.yaml"), "design.yaml differs")
    print(f"ok   optimize --service: {int(m['perch_sweeps_submitted_total'])} sweeps on the "
          f"coordinator (up to {most} in flight at once on 2 workers), files identical to the "
          f"in-process run ({j['evaluations']} evaluations, Pareto scan included)")


if __name__ == "__main__":
    main(test, "optimize-service", 44)

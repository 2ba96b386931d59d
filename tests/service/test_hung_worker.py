"""A hung worker: one worker stops running jobs after two of them while its DDS traffic (and
so its AUTOMATIC liveliness) carries on. Its jobs pass their deadline and are re-issued to
the healthy worker; the sweep completes with the envelope of `perch run`."""

import os

from harness import check, identical, cells_exact, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: hung-worker
samples_per_cell: 30
"""


def test(c):
    c.start_coordinator(args=["--job-deadline", "2"])
    c.start_worker("hangs", args=["--test-hang-after", "2"])
    c.start_worker("healthy")
    c.wait_workers(2)
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep)
    w = c.watch(sid)
    check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
    log = open(c.coordinator.log_path).read()
    check("past its deadline" in log, "no deadline re-issue logged")
    m = c.metrics()
    check(m["perch_workers_alive"] == 2, "the hung worker should still look alive to DDS")
    check(m["perch_jobs_reissued_total"] >= 1, "nothing re-issued")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope differs")
    check(cells_exact(f"{dist}/envelope.json", 30), "per-cell n is not exact")
    print(f"ok   hung worker's jobs re-issued after their deadline "
          f"({int(m['perch_jobs_reissued_total'])} re-issued); envelope identical")


if __name__ == "__main__":
    main(test, "hung-worker", 37)

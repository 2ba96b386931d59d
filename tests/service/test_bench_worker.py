"""A worker started with --bench-null-jobs answers jobs without simulating (every trajectory
a solver_error): it must never contribute to a real sweep. A coordinator not in bench mode
refuses it (perch_rejected_messages_total{reason="bench_worker"}, not listed by
`perch workers`), the real worker does all the work and the envelope is byte-identical to
`perch run`. A coordinator started with --bench-null-jobs accepts it (scheduler benchmarks).
Also: a worker with no coordinator logs on which domain and configuration it waits."""

import os

from harness import check, identical, cells_exact, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: bench-worker
samples_per_cell: 100
normal_velocity: {min: 0.2, max: 3.7, count: 12}
tangential_velocity: {min: 0.0, max: 1.0, count: 6}
"""


def test(c):
    # Workers started before any coordinator say where they are waiting for one.
    c.start_worker("bench", threads=2, args=["--bench-null-jobs"])
    real = c.start_worker("real")
    c.wait_until("the worker's waiting line", lambda: f"waiting for a coordinator on DDS domain "
                 f"{c.domain} (the built-in loopback configuration)" in open(real.log_path).read(), 20)
    print("ok   a worker without a coordinator logs the domain and configuration it waits on")
    c.start_coordinator()
    c.wait_workers(1)
    m = c.wait_until("the bench worker refused", lambda: (lambda m: m if m.get(
        'perch_rejected_messages_total{reason="bench_worker"}', 0) > 0 else None)(c.metrics()), 20)
    check(m["perch_workers_alive"] == 1, f"{m['perch_workers_alive']} workers alive, expected 1")
    workers = c.perch("workers").stdout
    check("real" in workers and "bench" not in workers, f"perch workers:\n{workers}")
    print("ok   --bench-null-jobs worker refused (bench_worker), not listed by perch workers")
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep)
    w = c.watch(sid)
    check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"),
          "envelope differs from perch run: null results were stored")
    check(cells_exact(f"{dist}/envelope.json", 100), "per-cell n is not exact")
    log = open(c.coordinator.log_path).read()
    check("--bench-null-jobs" in log and "refused" in log, "the refusal is not logged")
    print("ok   sweep done by the real worker alone, envelope identical to perch run")

    # In bench mode the same worker is accepted.
    c.coordinator.stop()
    c.start_coordinator(db=os.path.join(c.tmp, "bench.sqlite"), args=["--bench-null-jobs"],
                        name="bench-coordinator")
    c.wait_workers(2)
    print("ok   a coordinator started with --bench-null-jobs accepts it")


if __name__ == "__main__":
    main(test, "bench-worker", 40)

"""A loaded machine is not a dead one: with CPU hogs of the test's own beside the service
(4 busy loops per core, bounded to 60 s, stopped by PID), a sweep completes with no worker
declared lost (no "lost (" in the coordinator's log, nothing re-issued) and the envelope is
byte-identical to `perch run`. Then, the hogs still running, one worker is killed with
SIGKILL: the coordinator still notices within a few seconds (its liveliness lease, 0.5 s,
expires; service_worker_death_test measures the same without load). The trade-off:
service/PROTOCOL.md, "Failures"."""

import os
import time

from harness import check, identical, cells_exact, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: loaded-machine
samples_per_cell: 40
"""


def test(c):
    c.start_coordinator()
    # Workers as they start by default: a runner thread per core each (oversubscribed too).
    c.start_worker("w1", threads=os.cpu_count())
    victim = c.start_worker("w2", threads=os.cpu_count())
    c.wait_workers(2)
    hogs = [c.start(f"hog{i}", ["timeout", "60", "sh", "-c", "while :; do :; done"])
            for i in range(4 * os.cpu_count())]
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep)
    w = c.watch(sid)
    running = sum(h.alive() for h in hogs)
    log = open(c.coordinator.log_path).read()
    # Still loaded: a worker that really dies is noticed within a few seconds.
    killed = time.time()
    victim.kill()

    def w2_lost():
        lines = c.coordinator.tail(50).splitlines()
        return any("worker w2 (" in l and "lost (" in l for l in lines) and time.time()

    noticed = c.wait_until("the killed worker to be declared lost", w2_lost, 30, interval=0.02)
    delay = noticed - killed
    hogs_during_kill = sum(h.alive() for h in hogs)
    for h in hogs:
        h.stop()
    check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
    check(running == len(hogs), f"only {running} of {len(hogs)} hogs ran to the end of the sweep")
    lost = [l for l in log.splitlines() if "lost (" in l]
    check(not lost, f"workers declared lost on a loaded machine:\n" + "\n".join(lost))
    m = c.metrics()
    check(m["perch_jobs_reissued_total"] == 0, f"{m['perch_jobs_reissued_total']} jobs re-issued")
    print(f"ok   sweep under {len(hogs)} CPU hogs on {os.cpu_count()} cores: no worker lost, "
          "nothing re-issued")
    check(hogs_during_kill == len(hogs), "the hogs ended before the kill was noticed")
    check(delay < 3.0, f"a killed worker was noticed only after {delay:.1f} s under load")
    print(f"ok   a worker killed under the same load was declared lost after {delay:.2f} s")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope differs from perch run")
    check(cells_exact(f"{dist}/envelope.json", 40), "per-cell n is not exact")
    print("ok   envelope identical to perch run")


if __name__ == "__main__":
    main(test, "loaded-machine", 42)

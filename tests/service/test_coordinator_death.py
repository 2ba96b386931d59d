"""Coordinator death: the coordinator is killed with SIGKILL mid-sweep and started again on
the same database. It takes a new epoch, resumes without redoing any job whose result was
stored, workers stay up and drop the dead epoch's work, and the envelope is byte-identical
to `perch run`."""

import os
import re
import time

from harness import check, identical, cells_exact, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: coordinator-death
samples_per_cell: 300
"""


def test(c):
    c.start_coordinator(name="coordinator-1")
    c.start_worker("w1")
    c.start_worker("w2")
    c.wait_workers(2)
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep)
    c.wait_until("some results", lambda: c.metrics()["perch_jobs_completed_total"] >= 40, 60)
    first = c.coordinator
    first.kill()  # SIGKILL mid-sweep
    first.popen.wait()
    stored_before = c.db_query("SELECT COUNT(*) FROM results WHERE sweep_id = ?", sid)[0][0]
    total = c.db_query("SELECT jobs_total FROM sweeps WHERE sweep_id = ?", sid)[0][0]
    check(0 < stored_before < total, f"{stored_before} of {total} stored at the kill")
    print(f"ok   coordinator killed with {stored_before} of {total} jobs stored")

    time.sleep(1)  # workers keep running on their own
    c.start_coordinator(name="coordinator-2")
    w = c.watch(sid)
    check(w.returncode == 0, f"watch after restart exited {w.returncode}: {w.stderr}")
    log = open(c.coordinator.log_path).read()
    m = re.search(r"resuming sweep \S+: (\d+) of (\d+) jobs stored", log)
    check(m and int(m.group(1)) == stored_before and int(m.group(2)) == total, f"resume line: {m and m.group(0)}")
    epochs = dict(c.db_query("SELECT epoch, COUNT(*) FROM results WHERE sweep_id = ? GROUP BY epoch", sid))
    check(epochs.get(1) == stored_before and sum(epochs.values()) == total, f"results by epoch {epochs}")
    redone = c.db_query(
        "SELECT COUNT(*) FROM attempts a JOIN results r ON a.sweep_id = r.sweep_id AND a.job_id = r.job_id "
        "WHERE a.sweep_id = ? AND a.epoch = 2 AND r.epoch = 1", sid)[0][0]
    check(redone == 0, f"{redone} stored jobs were issued again after the restart")
    print(f"ok   resumed in epoch 2: {stored_before} jobs kept, {total - stored_before} run, 0 redone")
    mm = c.metrics()
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope differs from perch run")
    check(cells_exact(f"{dist}/envelope.json", 300), "per-cell n is not exact")
    stale = mm.get('perch_rejected_messages_total{reason="stale_epoch"}', 0)
    print(f"ok   envelope identical to perch run ({int(stale)} results of the dead epoch dropped)")


if __name__ == "__main__":
    main(test, "coordinator-death", 33)

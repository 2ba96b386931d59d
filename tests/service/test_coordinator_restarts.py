"""Coordinator restarts without stalls: the coordinator is killed with SIGKILL three times
during one sweep while both workers keep running, and restarted on the same database each
time. Every job that was in flight is running again at once (no job waits for its deadline:
no attempt ends in `timeout`, no "past its deadline" in any coordinator's log), the attempts
table says why each unfinished attempt of a dead epoch ended (`coordinator_restart`), a
`perch watch` started before the first kill keeps waiting through every restart, saying so
on stderr, and exits 0; the envelope is byte-identical to `perch run`."""

import os
import subprocess
import time

from harness import check, identical, cells_exact, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: coordinator-restarts
samples_per_cell: 100
"""


def test(c):
    c.start_coordinator(name="coordinator-1")
    c.start_worker("w1")
    c.start_worker("w2")
    c.wait_workers(2)
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep)
    total = c.db_query("SELECT jobs_total FROM sweeps WHERE sweep_id = ?", sid)[0][0]
    watch = subprocess.Popen([f"{c.bin}/perch", "watch", sid, "--timeout", "120"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=c.env)
    stored = lambda: c.db_query("SELECT COUNT(*) FROM results WHERE sweep_id = ?", sid)[0][0]
    coordinators = [c.coordinator]
    for k, fraction in enumerate((0.2, 0.45, 0.7), start=2):
        c.wait_until(f"{fraction:.0%} stored", lambda: stored() >= fraction * total, 120, 0.05)
        c.coordinator.kill()  # SIGKILL with jobs in flight on both workers
        c.coordinator.popen.wait()
        at_kill = stored()
        time.sleep(3.5)  # the workers keep running (and finish jobs nobody will accept)
        c.start_coordinator(name=f"coordinator-{k}")
        coordinators.append(c.coordinator)
        print(f"ok   coordinator killed with {at_kill} of {total} jobs stored, restarted (epoch {k})")
    out, err = watch.communicate(timeout=300)
    check(watch.returncode == 0, f"watch exited {watch.returncode}: {err}")
    check("waiting" in err, f"watch did not say it was waiting for the coordinator: {err!r}")
    print("ok   perch watch kept waiting through the restarts (said so on stderr), exit 0")
    for p in coordinators:
        log = open(p.log_path).read()
        check("past its deadline" not in log, f"{p.name} re-issued by deadline:\n{p.tail()}")
    outcomes = dict(c.db_query("SELECT outcome, COUNT(*) FROM attempts WHERE sweep_id = ? "
                               "GROUP BY outcome", sid))
    check(outcomes.get("timeout", 0) == 0, f"attempts ended by deadline: {outcomes}")
    unexplained = c.db_query(
        "SELECT COUNT(*) FROM attempts a WHERE a.sweep_id = ? AND a.epoch < 4 AND a.outcome = 'issued' "
        "AND NOT EXISTS (SELECT 1 FROM results r WHERE r.sweep_id = a.sweep_id AND "
        "r.job_id = a.job_id AND r.epoch = a.epoch AND r.attempt = a.attempt)", sid)[0][0]
    check(unexplained == 0, f"{unexplained} unfinished attempts of dead epochs still read 'issued'")
    check(outcomes.get("coordinator_restart", 0) > 0, f"no coordinator_restart outcome: {outcomes}")
    print(f"ok   no job re-issued by deadline; attempts by outcome: {outcomes}")
    epochs = dict(c.db_query("SELECT epoch, COUNT(*) FROM results WHERE sweep_id = ? GROUP BY epoch", sid))
    check(sum(epochs.values()) == total and len(epochs) == 4, f"results by epoch {epochs}")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope differs from perch run")
    check(cells_exact(f"{dist}/envelope.json", 100), "per-cell n is not exact")
    print(f"ok   envelope identical to perch run (results by epoch {epochs})")

    # perch status of the finished sweep: a header, figures from the stored submit and
    # finish times that neither fall as time passes nor jump after another restart, no ETA.
    def row(sweep_id):
        lines = c.perch("status", sweep_id).stdout.splitlines()
        check(lines[0].split()[:3] == ["SWEEP", "STATE", "DONE"], f"no header: {lines}")
        return lines[1]
    first = row(sid)
    time.sleep(1.5)
    check(row(sid) == first, f"a finished sweep's status changed with time:\n{first}\n{row(sid)}")
    c.coordinator.kill()
    c.coordinator.popen.wait()
    c.start_coordinator(name="coordinator-5")
    check(row(sid) == first, f"a finished sweep's status changed after a restart:\n{first}\n{row(sid)}")
    (sub, fin), = c.db_query("SELECT submitted_ms, finished_ms FROM sweeps WHERE sweep_id = ?", sid)
    f = first.split()
    check(f[1] == "complete" and f[5] == "-", f"state / ETA: {first}")
    rate = int(f[4].replace(",", ""))
    check(abs(rate - 75600 / ((fin - sub) / 1000)) <= 1, f"rate {rate} for {(fin - sub) / 1000} s")
    print(f"ok   perch status of the finished sweep stays put (time, restart): {first}")
    other = c.submit(sweep)
    c.perch("cancel", other)
    f = row(other).split()
    check(f[1] == "cancelled" and f[5] == "-", f"a cancelled sweep shows an ETA: {f}")
    print("ok   a cancelled sweep shows no ETA")


if __name__ == "__main__":
    main(test, "coordinator-restarts", 41)

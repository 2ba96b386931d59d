"""Bad input never reaches the store: a malformed sweep is refused at submit with the same
error `perch run` gives; random bytes on every topic, results for unknown sweeps or jobs,
of a stale epoch, or from a worker that was not assigned the job are dropped and counted
(perch_rejected_messages_total), the workers survive them, and the envelope stays the one
of `perch run`. A client with no coordinator gets a clear error."""

import os
import subprocess

from harness import check, identical, cells_exact, main

BAD = """samples_per_cell: 4
normal_velocity: {min: 0.5, max: 2.0, count: 4}
uncertainty:
  - {parameter: foam.normal_damping, kind: uniform, lower: 3, upper: 1}
"""
SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: bad-input
samples_per_cell: 200
"""


def test(c):
    r = c.perch("status", check_rc=False, timeout=60)
    check(r.returncode == 1 and "no coordinator answered on DDS domain" in r.stderr, r.stderr)
    print("ok   no coordinator: clear error, exit 1")

    c.start_coordinator()
    c.start_worker("w1")
    c.start_worker("w2")
    c.wait_workers(2)
    bad = c.write_sweep("bad.yaml", BAD)
    sub = c.perch("submit", bad, check_rc=False)
    run = c.perch("run", bad, "--out", os.path.join(c.tmp, "never"), check_rc=False)
    check(sub.returncode == 2 and run.returncode == 2, f"exit codes {sub.returncode} {run.returncode}")
    strip = lambda s: s.split(": ", 1)[1]
    check(strip(sub.stderr) == strip(run.stderr), f"submit: {sub.stderr!r} run: {run.stderr!r}")
    check("bad.yaml:4:5: uncertainty[0]: a uniform distribution needs lower < upper" in sub.stderr,
          sub.stderr)
    check(c.db_query("SELECT COUNT(*) FROM sweeps")[0][0] == 0, "a refused sweep was stored")
    print("ok   malformed sweep refused at submit with perch run's error")

    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep)
    # Forged results for the sweep's last job (4 cells from 752): still pending when they
    # arrive, so they are refused as not assigned (a stored job would count a duplicate).
    inj = subprocess.run([f"{c.bin}/perch-dds-inject", "--domain", str(c.domain), "--sweep", sid,
                          "--first-cell", "752", "--cells", "4", "--samples", "200"],
                         capture_output=True, text=True, env=c.env, timeout=60)
    check(inj.returncode == 0, f"injector: {inj.stderr}")
    sent = {}
    for line in inj.stdout.splitlines():
        _, reason, n = line.split()
        sent[reason] = int(n)
    w = c.watch(sid)
    check(w.returncode == 0, f"watch: {w.returncode}")
    m = c.metrics()
    rej = lambda reason: m.get(f'perch_rejected_messages_total{{reason="{reason}"}}', 0)
    for reason in ("unknown_sweep", "unknown_job", "stale_epoch"):
        check(rej(reason) >= sent[reason], f"{reason}: sent {sent[reason]}, counted {rej(reason)}")
    forged = rej("not_assigned") + m["perch_results_duplicate_total"]
    check(forged >= sent["not_assigned"], f"not_assigned: sent {sent['not_assigned']}, counted {forged}")
    # (random bytes that happen to parse as a result name a random worker: forged_result)
    garbage = sum(rej(r) for r in ("malformed_result", "malformed_worker_status", "malformed_request",
                                   "forged_result"))
    check(garbage >= sent["garbage"], f"garbage: sent {sent['garbage']}, counted {garbage}")
    print(f"ok   {sum(sent.values())} hostile frames dropped and counted: "
          + ", ".join(f"{r} {int(rej(r))}" for r in ("unknown_sweep", "unknown_job", "stale_epoch",
                                                      "not_assigned", "malformed_result",
                                                      "malformed_worker_status", "malformed_request")))
    check(all(p.alive() for p in c.procs), "a process died of the garbage")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "an injected result was stored")
    check(cells_exact(f"{dist}/envelope.json", 200), "per-cell n is not exact")
    print("ok   envelope identical to perch run: nothing injected was stored")


if __name__ == "__main__":
    main(test, "bad-input", 35)

"""Least privilege: each identity of the lab PKI may create exactly the writers and readers
of its role (deploy/security/README.md), and Perch says which permission is missing when it
may not. Then a worker whose permissions do not allow publishing results
(make-lab-pki.sh --add worker NAME --publish perch_worker_status ...) joins a secured
coordinator: it is given jobs and runs them, but cannot create its results writer; it logs
which permission is missing, the coordinator stores nothing from it, re-issues its jobs when
their deadline passes, and a proper worker completes the sweep with perch run's envelope."""

import os
import re
import time

from seclib import SMALL, check, config, harness, make_pki, probe, stored

# (identity, topic it tries to publish on, partition, allowed)
ID = "0123456789abcdef"
PUBLISH = [
    ("client-1", "perch_requests", "", True),
    ("client-1", "perch_results", "", False),
    ("client-1", "perch_worker_status", "", False),
    ("client-1", "perch_coordinator", "", False),
    ("worker-1", "perch_worker_status", "", True),
    # Results only in its own partitions (r/worker-1/<worker id>).
    ("worker-1", "perch_results", f"r/worker-1/{ID}", True),
    ("worker-1", "perch_results", "", False),
    ("worker-1", "perch_results", f"r/worker-noresults/{ID}", False),
    ("worker-1", "perch_requests", "", False),
    ("worker-1", "perch_sweeps", "", False),
    ("worker-1", "perch_coordinator", "", False),
    ("worker-1", "perch_replies", "", False),
    ("coordinator", "perch_coordinator", "", True),
    ("coordinator", "perch_sweeps", "", True),
    ("coordinator", "perch_replies", "", True),
    ("coordinator", "perch_results", "", False),
    ("coordinator", "perch_results", f"r/worker-1/{ID}", False),
    ("coordinator", "perch_worker_status", "", False),
    ("coordinator", "perch_requests", "", False),
    # Assignments only in worker partitions (w/*), never in the default partition.
    ("coordinator", "perch_assignments", "", False),
    ("coordinator", "perch_assignments", f"w/worker-1/{ID}", True),
    ("worker-noresults", "perch_worker_status", "", True),
    ("worker-noresults", "perch_results", f"r/worker-noresults/{ID}", False),
]


def test(c):
    pki = make_pki(c, "pki", "--workers", "worker-1", "--clients", "client-1")
    make_pki(c, "pki", "--add", "worker", "worker-noresults", "--publish", "perch_worker_status",
             "--subscribe", "perch_coordinator perch_sweeps perch_assignments@w/{name}/*")
    cfg = {n: config(pki, n) for n in ("coordinator", "worker-1", "client-1", "worker-noresults")}

    for who, topic, part, allowed in PUBLISH:
        r = probe(c, cfg[who], "--publish", topic, "--partition", part)
        check(r["created"], f"{who}: {r}")
        check(r["published"] == allowed, f"{who} publishing on {topic} in {part!r}: {r}")
        if not allowed:
            check(f"does not allow publish on {topic}" in r["error"], f"unclear error: {r['error']}")
    print(f"ok   {len(PUBLISH)} writers: each identity may publish exactly its role's topics "
          "(a worker its results only in its own partitions)")

    # Readers are created with the bus: one forbidden subscription and the process cannot start.
    r = probe(c, cfg["client-1"], "--seconds", "0.1")
    check(not r["created"] and "does not allow subscribe on perch_coordinator" in r["error"], str(r))
    r = probe(c, cfg["worker-1"], "--seconds", "0.1")
    check(not r["created"]
          and "does not allow subscribe on perch_assignments (default partition)" in r["error"], str(r))
    r = c.perch("status", config=cfg["worker-1"], check_rc=False, timeout=60)
    check(r.returncode == 1 and "does not allow subscribe on perch_replies" in r.stderr,
          f"perch status with a worker's identity: {r.returncode} {r.stderr}")
    print("ok   readers: a client cannot read the coordinator's topics, a worker reads assignments "
          "only in worker partitions and cannot act as a client")

    # A worker that may not publish results.
    c.start_coordinator(config=cfg["coordinator"], args=["--job-deadline", "2"])
    bad = c.start_worker("worker-noresults", config=cfg["worker-noresults"])
    c.wait_workers(1)
    small = c.write_sweep("small.yaml", SMALL)
    sid = c.submit(small, config=cfg["client-1"])
    c.wait_until("jobs assigned to worker-noresults",
                 lambda: c.metrics().get("perch_jobs_assigned_total", 0) >= 2, 20)
    c.wait_until("worker-noresults to log the missing permission",
                 lambda: "does not allow publish on perch_results" in bad.tail(200), 20)
    time.sleep(3)
    m = c.metrics()
    check(m["perch_jobs_completed_total"] == 0 and stored(c, sid) == (0, 0),
          f"something was stored from worker-noresults: {stored(c, sid)}")
    check(bad.alive(), "worker-noresults died")
    line = next(l for l in bad.tail(200).splitlines() if "perch_results" in l)
    print(f"ok   worker-noresults ran {int(m['perch_jobs_assigned_total'])} assigned jobs, nothing "
          f"stored; it logs:\n       {line.strip()}")

    c.start_worker("worker-1", config=cfg["worker-1"])
    w = c.watch(sid, config=cfg["client-1"])
    check(w.returncode == 0, f"watch: {w.returncode} {w.stdout}")
    ids = dict(re.findall(r"worker (\S+) \(([0-9a-f]+), \d+ threads\) joined", c.coordinator.tail(500)))
    check(set(ids) == {"worker-noresults", "worker-1"}, f"joined: {ids}")
    # Schema 2 stores worker ids as the log's 16 hex digits.
    senders = {row[0] for row in c.db_query("SELECT worker_id FROM results WHERE sweep_id = ?", sid)}
    check(senders == {ids["worker-1"]},
          f"results from {senders}, worker-1 is {ids['worker-1']}")
    check(stored(c, sid) == (27, 864), f"results table: {stored(c, sid)}")
    m = c.metrics()
    check(m["perch_jobs_reissued_total"] >= 1, f"no job of worker-noresults was re-issued: {m}")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"), config=cfg["client-1"])
    emb = c.run_embedded(small, os.path.join(c.tmp, "emb"))
    check(harness.identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope differs from perch run")
    print(f"ok   worker-1 completed the sweep ({int(m['perch_jobs_reissued_total'])} jobs re-issued "
          "from worker-noresults): all 27 results from worker-1, envelope identical to perch run")


if __name__ == "__main__":
    harness.main(test, "security-least-privilege", 62)

"""Per-worker permissions: each worker identity of the lab PKI reads assignments only in its
own partition (w/NAME/<id>) and writes results only in its own (r/NAME/<id>), and the
coordinator takes a result's worker from the partition it read it in.

A worker-2 identity tries to read worker-1's assignments (its exact partition, and "w/*")
and to write results in worker-1's results partition: Cyclone refuses each reader and writer
(Not Allowed By Security). Then, during a sweep run by the real worker-1 and worker-2, a
second worker-2 process announces itself, reads its own assignments and publishes results in
its own partition that claim, in their payload, to be worker-1's: the coordinator counts them
as forged_result and stores nothing from them. Every stored result is from the real workers,
and the envelope is byte-identical to `perch run`'s. (worker-2 is issued with
make-lab-pki.sh --add after the lab PKI exists, and stores results like worker-1.)"""

import os
import re

from seclib import check, config, harness, make_pki, probe, start_probe, finish_probe, stored

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: partitions
samples_per_cell: 60
normal_velocity: {min: 0.2, max: 3.6, count: 18}
tangential_velocity: {min: 0.0, max: 1.0, count: 6}
"""
REFUSED = "Not Allowed By Security"


def test(c):
    pki = make_pki(c, "pki", "--workers", "worker-1", "--clients", "client-1")
    make_pki(c, "pki", "--add", "worker", "worker-2")  # a worker added later gets its own grant
    cfg = {n: config(pki, n) for n in ("coordinator", "worker-1", "worker-2", "client-1")}
    c.start_coordinator(config=cfg["coordinator"], args=["--job-deadline", "3"])
    c.start("worker-1", [f"{c.bin}/perch-worker", "--threads", "1"], config=cfg["worker-1"])
    c.start("worker-2", [f"{c.bin}/perch-worker", "--threads", "1"], config=cfg["worker-2"])
    c.wait_workers(2)
    joined = dict(re.findall(r"worker (\S+) \(([0-9a-f]{16}), \d+ threads\) joined",
                             c.coordinator.tail(500)))
    check(set(joined) == {"worker-1", "worker-2"}, f"joined: {joined}")
    w1 = joined["worker-1"]

    # What worker-2's identity may and may not create (each a fresh participant).
    cases = [
        ("--subscribe", "perch_assignments", f"w/worker-1/{w1}", False),
        ("--subscribe", "perch_assignments", "w/*", False),
        ("--subscribe", "perch_assignments", f"w-{w1}", False),
        ("--subscribe", "perch_assignments", "w/worker-2/0123456789abcdef", True),
        ("--subscribe", "perch_results", f"r/worker-1/{w1}", False),
        ("--publish", "perch_results", f"r/worker-1/{w1}", False),
        ("--publish", "perch_results", "r/*", False),
        ("--publish", "perch_results", "", False),
        ("--publish", "perch_results", "r/worker-2/0123456789abcdef", True),
        ("--publish", "perch_assignments", "w/worker-2/0123456789abcdef", False),
    ]
    for how, topic, part, allowed in cases:
        r = probe(c, cfg["worker-2"], how, topic, "--partition", part)
        ok = r["subscribed"] if how == "--subscribe" else r["published"]
        check(ok == allowed, f"worker-2 {how} {topic} in {part!r}: {r}")
        if not allowed:
            check(REFUSED in r["error"] and topic in r["error"], f"unclear refusal: {r['error']}")
    print(f"ok   {len(cases)} readers and writers of worker-2's identity: Cyclone refuses worker-1's "
          f"partitions (e.g. {probe(c, cfg['worker-2'], '--subscribe', 'perch_assignments', '--partition', f'w/worker-1/{w1}')['error'][:90]}...)")

    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep, config=cfg["client-1"])
    # A second process of worker-2's identity, filing results in worker-1's name.
    p = start_probe(c, cfg["worker-2"], "--as-worker", "--claim-worker", w1, "--sweep", sid,
                    "--first-cell", "0", "--cells", "4", "--samples", "60", "--seconds", "5",
                    "--forge", "20")
    r = finish_probe(p)
    check(r["created"] and r["publish_errors"] == 0 and r["published"].get("perch_results", 0) == 20,
          f"probe: {r}")
    w = c.watch(sid, config=cfg["client-1"])
    check(w.returncode == 0, f"watch: {w.returncode} {w.stdout}")
    m = c.metrics()
    forged = m.get('perch_rejected_messages_total{reason="forged_result"}', 0)
    check(forged >= 10, f"20 results in worker-1's name sent from worker-2's partition, {forged} refused")
    jobs = c.db_query("SELECT jobs_total FROM sweeps WHERE sweep_id = ?", sid)[0][0]
    check(stored(c, sid)[0] == jobs, f"results: {stored(c, sid)} of {jobs} jobs")
    senders = {row[0] for row in c.db_query("SELECT worker_id FROM results WHERE sweep_id = ?", sid)}
    check(senders == set(joined.values()), f"results from {senders}, workers are {joined}")
    print(f"ok   {int(forged)} results in worker-1's name from worker-2's partition refused "
          f"(forged_result); all {jobs} results from the real workers, both of them")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"), config=cfg["client-1"])
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(harness.identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"),
          "envelope differs from perch run")
    print("ok   envelope identical to perch run")


if __name__ == "__main__":
    harness.main(test, "security-worker-partitions", 68)

"""The service end to end on loopback: a sweep through coordinator + 2 workers gives the
envelope of `perch run` byte for byte; envelopes can be fetched while running; sweeps
share workers fairly; cancel and watch exit codes; workers are listed."""

import json
import os
import time

from harness import Failure, check, identical, cells_exact, main


SMALL = """extends: $SRC/client/examples/vertical-wall.yaml
name: small
samples_per_cell: 8
normal_velocity: {min: 0.2, max: 3.6, count: 18}
tangential_velocity: {min: 0.0, max: 1.0, count: 6}
"""
BIG = """extends: $SRC/client/examples/vertical-wall.yaml
name: big
samples_per_cell: 200
"""


def test(c):
    c.start_coordinator()
    c.start_worker("w1")
    c.start_worker("w2")
    c.wait_workers(2)
    r = c.perch("workers")
    check("2 workers" in r.stdout and "w1" in r.stdout and "w2" in r.stdout, r.stdout)

    small = c.write_sweep("small.yaml", SMALL)
    sid = c.submit(small)
    w = c.watch(sid)
    check(w.returncode == 0 and "complete" in w.stdout, f"watch: {w.returncode} {w.stdout}")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(small, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope.csv differs from perch run")
    check(identical(f"{dist}/envelope.json", f"{emb}/envelope.json"), "envelope.json differs")
    check(cells_exact(f"{dist}/envelope.json", 8), "per-cell n is not exactly the planned samples")
    stored = c.db_query("SELECT COUNT(*), SUM(trajectories) FROM results WHERE sweep_id = ?", sid)[0]
    check(stored == (27, 864), f"results table: {stored}")
    print("ok   distributed envelope identical to perch run")

    # Two sweeps at once share the workers; the envelope can be read while they run.
    big = c.write_sweep("big.yaml", BIG)
    a = c.submit(big)
    b = c.submit(big)
    # Fair sharing from the moment both are there: progress over the same second. (The
    # first sweep keeps the head start of the work already queued at the workers, up to
    # queue_seconds of it, so cumulative percentages are not the measure.)
    time.sleep(0.7)
    sa, pa0 = c.status(a)
    sb, pb0 = c.status(b)
    time.sleep(1.0)
    sa, pa = c.status(a)
    sb, pb = c.status(b)
    check(sa == "running" and sb == "running", f"{sa} {sb}")
    da, db = pa - pa0, pb - pb0
    check(da > 2 and db > 2 and abs(da - db) < 0.25 * (da + db),
          f"unfair sharing over the same second: +{da:.1f}% vs +{db:.1f}%")
    print(f"ok   two sweeps share the workers: +{da:.1f}% and +{db:.1f}% over the same second "
          f"({pa:.0f}% and {pb:.0f}% after 1.7 s)")
    part = c.envelope(a, os.path.join(c.tmp, "partial"))
    j = json.load(open(f"{part}/envelope.json"))
    done = sum(cell["n"] for cell in j["cells"])
    check(not j["provenance"]["complete"] and 0 < done < 756 * 200, f"partial envelope: {done}")
    check(all(cell["n"] in (0, 200) for cell in j["cells"]), "a cell is half counted")
    print(f"ok   partial envelope while running: {done} trajectories")

    r = c.perch("cancel", b)
    check("cancelled" in r.stdout, r.stdout)
    w = c.watch(b)
    check(w.returncode == 3, f"watch of a cancelled sweep exited {w.returncode}")
    w = c.watch(a)
    check(w.returncode == 0, f"watch exited {w.returncode}")
    full = c.envelope(a, os.path.join(c.tmp, "full"))
    check(cells_exact(f"{full}/envelope.json", 200), "big sweep not exact")
    m = c.metrics()
    check(m["perch_store_ok"] == 1 and m["perch_workers_alive"] == 2, str(m))
    # A dozen client commands have come and gone: their writers' exits are not rejections.
    check(m.get('perch_rejected_messages_total{reason="malformed_request"}', 0) == 0,
          "client exits counted as malformed requests")
    print("ok   cancel, watch exit codes, metrics (no rejections from client exits)")

    # More than ten DDS participants on one host (the config raises MaxAutoParticipantIndex).
    for i in range(3, 13):
        c.start_worker(f"w{i}")
    c.wait_workers(12)
    r = c.perch("workers")
    check("12 workers" in r.stdout, r.stdout)
    print("ok   14 participants on one host (coordinator, 12 workers, a client)")

    r = c.perch("status", "no-such-sweep", check_rc=False)
    check(r.returncode == 2 and "no sweep 'no-such-sweep'" in r.stderr, r.stderr)


if __name__ == "__main__":
    main(test, "distributed", 31)

"""Server-sent events of the REST API (GET /api/v1/sweeps/ID/events) with a real
coordinator and worker: a 10,100-cell sweep streamed while it fills, the client disconnected
mid-sweep and reconnected with Last-Event-ID, and the cells it ends with must equal the
final envelope (`perch envelope ID --out`, over DDS) in every cell: nothing missed, nothing
truncated. A client connecting after the end gets every cell in batches. The delay from a
result being stored (results.received_ms) to its event arriving is measured and printed."""

import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from api_client import EventStream, request, wait_api  # noqa: E402
from harness import check, main  # noqa: E402

SWEEP = """name: events-10k
seed: 7
samples_per_cell: 12
configurations: [vertical]
normal_velocity: {min: 0.2, max: 3.7, count: 101}
tangential_velocity: {min: 0.0, max: 1.0, count: 100}
scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2.0}
"""
CELLS = 101 * 100


def read_until(stream, cells, stop, latencies=None, received=None):
    """Reads events into `cells` until stop(state) is true or the stream ends; returns
    (state, ids of cells events, progress events)."""
    state = {"events": 0, "ended": False, "end": None}
    ids, progress = [], []
    while not stop(state):
        ev = stream.next()
        if ev is None:
            break
        eid, kind, data, arrived = ev
        if kind == "cells":
            batch = json.loads(data)["cells"]
            for cell in batch:
                cells[cell["cell"]] = cell
            ids.append(int(eid))
            state["events"] += 1
            if latencies is not None and received is not None:
                latencies.append((int(eid), arrived))
        elif kind == "progress":
            progress.append(json.loads(data))
        elif kind == "end":
            state["ended"] = True
            state["end"] = json.loads(data)
    return state, ids, progress


def test(c):
    port = 20000 + c.domain
    c.start_coordinator(args=["--api-port", str(port)])
    wait_api(port)
    token = open(c.db + ".api-token").read().strip()
    auth = {"Authorization": f"Bearer {token}", "Content-Type": "application/yaml"}
    c.start_worker("w1", threads=1)
    c.wait_workers(1)
    r = request(port, "POST", "/api/v1/sweeps", SWEEP, auth)
    check(r.status == 201, r.body)
    sid = r.json()["sweep_id"]
    path = f"/api/v1/sweeps/{sid}/events"

    check(request(port, "GET", "/api/v1/sweeps/nope/events").status == 404, "unknown sweep")
    bad = request(port, "GET", path, headers={"Last-Event-ID": "abc"})
    check(bad.status == 400 and "not an event id" in bad.json()["error"], bad.body)

    cells = {}
    arrivals = []
    a = EventStream(port, path)
    check(a.status == 200 and a.resp.getheader("Content-Type") == "text/event-stream",
          f"stream status {a.status}")
    state, ids_a, progress_a = read_until(
        a, cells, lambda s: s["events"] >= 6 or s["ended"], arrivals, True)
    check(not state["ended"], "the sweep ended before the test could disconnect; make it larger")
    last = a.last_id
    a.close()
    seen_a = len(cells)
    time.sleep(1.0)  # results keep being stored while nobody listens
    b = EventStream(port, path, last_event_id=last)
    state, ids_b, progress_b = read_until(b, cells, lambda s: s["ended"], arrivals, True)
    b.close()
    check(state["ended"] and state["end"]["state"] == "complete", f"end event {state}")
    ids = ids_a + ids_b
    check(all(x < y for x, y in zip(ids, ids[1:])), "event ids do not increase")
    check(int(ids_b[0]) > int(last), "reconnect replayed old events")
    check(progress_a and all(0 <= p["progress"] <= 1 for p in progress_a + progress_b),
          "progress events")
    print(f"ok   stream: {len(ids_a)} cells events ({seen_a} cells) before the disconnect at id "
          f"{last}, {len(ids_b)} after reconnecting with Last-Event-ID; ended complete")

    out = c.envelope(sid, os.path.join(c.tmp, "final"))
    final = json.load(open(os.path.join(out, "envelope.json")))["cells"]
    check(len(final) == CELLS and all(x["n"] == 12 for x in final), "final envelope")
    fields = ("n", "k", "counts", "p_hat", "wilson", "dominant_failure", "uncertain_boundary",
              "mean_peak_rebound_force_n", "mean_limit_margin", "mean_latch_time_s")

    def same(got):
        missing = [i for i in range(CELLS) if i not in got]
        check(not missing, f"{len(missing)} cells never arrived (first {missing[:5]})")
        wrong = [i for i in range(CELLS)
                 if any(got[i][f] != final[i][f] for f in fields) or got[i]["panel"] != 0]
        check(not wrong, f"{len(wrong)} cells differ from the envelope, first {wrong[:3]}: "
                         f"{got[wrong[0]] if wrong else ''} vs {final[wrong[0]] if wrong else ''}")

    same(cells)
    print(f"ok   after the reconnect all {CELLS} cells equal perch envelope's, field by field")

    # Delay from storing to arrival: events after the first of each connection (those are
    # backlog by design).
    rows = dict(c.db_query("SELECT rowid, received_ms FROM results WHERE sweep_id = ?", sid))
    live = [(eid, t) for k, (eid, t) in enumerate(arrivals)
            if k != 0 and k != len(ids_a) and eid in rows]
    delays = [t * 1000 - rows[eid] for eid, t in live]
    if delays:
        print(f"note stored-to-client delay over {len(delays)} live events: median "
              f"{statistics.median(delays):.0f} ms, max {max(delays):.0f} ms (goal: within 1 s)")
        # Only a gross failure (polling of seconds, a stuck stream) fails the test here.
        check(statistics.median(delays) < 5000, "events arrive seconds after the results")

    fresh = {}
    d = EventStream(port, path)
    state, ids_d, _ = read_until(d, fresh, lambda s: s["ended"])
    d.close()
    check(state["ended"] and len(ids_d) > 1, f"fresh stream: {len(ids_d)} batches")
    same(fresh)
    print(f"ok   a client connecting after the end gets all {CELLS} cells in {len(ids_d)} "
          "batches, then end")
    check(c.coordinator.alive(), "coordinator died")


if __name__ == "__main__":
    main(test, "api-events", 81)

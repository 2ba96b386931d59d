"""How soon a stored result reaches the dashboard page: a real coordinator (--api-port) and
worker on a loopback DDS domain, the page in Debian's headless chromium, a sweep filling
while it watches. The page records, per `cells` event, its id (the SQLite row id of the
newest result it covers) and Date.now() when it arrived and when it was drawn
(SweepView.arrivals); the coordinator's database has each result's received_ms. Both
clocks are this machine's. Prints the median, 90th percentile and max delay over the
live events (the ones that arrived while the sweep ran, not the catch-up at page load).

    PERCH_BIN=$PWD/build/bin PERCH_SRC=$PWD /usr/bin/python3 bench/dashboard_latency_bench.py \\
        [--cells-vn 36] [--cells-vt 21] [--samples 40] [--threads 1]
"""

import argparse
import os
import statistics
import sys
import time

SRC = os.environ.get("PERCH_SRC", os.getcwd())
sys.path.insert(0, os.path.join(SRC, "tests", "service"))
sys.path.insert(0, os.path.join(SRC, "tests", "web"))
from api_client import request, wait_api  # noqa: E402
from harness import Cluster, check  # noqa: E402
from test_dashboard import Browser  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells-vn", type=int, default=36)
    ap.add_argument("--cells-vt", type=int, default=21)
    ap.add_argument("--samples", type=int, default=40)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--domain", type=int, default=88)
    a = ap.parse_args()
    c = Cluster("dashboard-latency", a.domain)
    browser = None
    try:
        port = 20000 + c.domain
        c.start_coordinator(args=["--api-port", str(port)])
        wait_api(port)
        c.start_worker("w1", threads=a.threads)
        c.wait_workers(1)
        token = open(c.db + ".api-token").read().strip()
        auth = {"Authorization": f"Bearer {token}", "Content-Type": "application/yaml"}
        text = (f"name: latency\nseed: 7\nsamples_per_cell: {a.samples}\n"
                "configurations: [vertical]\n"
                f"normal_velocity: {{min: 0.2, max: 3.7, count: {a.cells_vn}}}\n"
                f"tangential_velocity: {{min: 0.0, max: 1.0, count: {a.cells_vt}}}\n"
                "scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2.0}\n")
        browser = Browser(c.tmp, c.tmp, "latency")
        r = request(port, "POST", "/api/v1/sweeps", text, auth)
        check(r.status == 201, f"submit: {r.status} {r.body}")
        sid = r.json()["sweep_id"]
        browser.open(f"http://127.0.0.1:{port}/#sweep={sid}")
        loaded_ms = browser.js("return Date.now()")
        browser.wait("the end", "return window.perch.views[0].ended", timeout=1800)
        time.sleep(0.3)
        arrivals = browser.js("return window.perch.views[0].arrivals")
        rows = dict(c.db_query("SELECT rowid, received_ms FROM results WHERE sweep_id = ?", sid))
        first_id = arrivals[0][0] if arrivals else 0
        arrived, drawn = [], []
        for eid, at, shown in arrivals[1:]:  # the first event is the catch-up at load
            if eid not in rows or eid == first_id:
                continue
            arrived.append(at - rows[eid])
            if shown is not None:
                drawn.append(shown - rows[eid])
        check(arrived, "no live events (the sweep ended before the page connected)")

        def figures(v):
            v = sorted(v)
            return (f"median {statistics.median(v):.0f} ms, 90% {v[int(0.9 * (len(v) - 1))]:.0f} "
                    f"ms, max {v[-1]:.0f} ms")
        total = a.cells_vn * a.cells_vt
        print(f"sweep {sid}: {total} cells x {a.samples} samples, one worker x {a.threads} "
              f"thread(s); page loaded {loaded_ms - min(rows.values())} ms after the first "
              f"result; load average {os.getloadavg()[0]:.1f}")
        print(f"result stored -> cells event in the page: {figures(arrived)} over "
              f"{len(arrived)} live events")
        if drawn:
            print(f"result stored -> drawn on the canvas:     {figures(drawn)}")
    finally:
        if browser:
            browser.quit()
        c.stop_all()


if __name__ == "__main__":
    main()

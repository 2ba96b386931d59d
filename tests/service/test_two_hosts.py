"""Two hosts: the coordinator (and the client) in one network namespace, two workers in
another, joined by a veth pair with addresses of the test's own (10.77.<n>.1/.2). Each side's
Cyclone configuration is restricted to its veth, without multicast, with explicit peers.
The sweep completes; the link is then cut for 3 s mid-sweep and restored, and the sweep
still completes with the envelope of `perch run`."""

import os
import time

from harness import TwoHosts, check, identical, cells_exact, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: two-hosts
samples_per_cell: 200
"""

CONFIG = """<?xml version="1.0" encoding="UTF-8"?>
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface name="{dev}"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
      <Peers><Peer address="{a}"/><Peer address="{b}"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
"""


def test(c):
    with TwoHosts(("perch-a", "perch-b"), ("pva", "pvb"), 77, 0) as h:
        try:
            run(c, h)
        finally:
            c.stop_all()


def run(c, h):
    na, nb, va, vb, addr_a, addr_b = h.na, h.nb, h.va, h.vb, h.addr_a, h.addr_b
    ip = h.ip
    cfg_a = c.write_sweep("cyclone-a.xml", CONFIG.format(dev=va, a=addr_a, b=addr_b))
    cfg_b = c.write_sweep("cyclone-b.xml", CONFIG.format(dev=vb, a=addr_a, b=addr_b))

    c.start_coordinator(netns=na, config=cfg_a)
    c.start_worker("w1", netns=nb, config=cfg_b)
    c.start_worker("w2", netns=nb, config=cfg_b)
    c.wait_workers(2, netns=na)
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))

    first = c.submit(sweep, netns=na, config=cfg_a)
    w = c.watch(first, netns=na, config=cfg_a)
    check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
    dist = c.envelope(first, os.path.join(c.tmp, "d1"), netns=na, config=cfg_a)
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope differs (no cut)")
    print("ok   sweep across two namespaces: envelope identical to perch run")

    second = c.submit(sweep, netns=na, config=cfg_a)
    c.wait_until("progress", lambda: c.metrics(na)["perch_jobs_completed_total"] >= 189 + 30, 60)
    ip("-n", na, "link", "set", va, "down")
    time.sleep(3)
    alive = c.metrics(na)["perch_workers_alive"]
    ip("-n", na, "link", "set", va, "up")
    check(alive == 0, f"{alive} workers still alive with the link cut")
    w = c.watch(second, netns=na, config=cfg_a)
    check(w.returncode == 0, f"watch after the cut: {w.returncode} {w.stderr}")
    dist = c.envelope(second, os.path.join(c.tmp, "d2"), netns=na, config=cfg_a)
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope differs after the cut")
    check(cells_exact(f"{dist}/envelope.json", 200), "per-cell n is not exact")
    m = c.metrics(na)
    print(f"ok   link cut for 3 s mid-sweep: completed, identical envelope; "
          f"{int(m['perch_jobs_reissued_total'])} jobs re-issued")


if __name__ == "__main__":
    main(test, "two-hosts", 34)

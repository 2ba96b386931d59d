"""Worker death: during a sweep of 1,512,000 trajectories a worker is killed with SIGKILL every
1.5 s and a new one started (sized for >= 3 kills after the trajectory speed-up of issue 17:
453,600 trajectories finished in 6.7 s, two kills). The coordinator re-issues the dead worker's jobs within about a
second of the liveliness lease (0.5 s) expiring, and the final envelope is byte-identical to
`perch run` with exactly the planned samples in every cell."""

import os
import re
import time
from datetime import datetime

from harness import check, identical, cells_exact, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: worker-death
samples_per_cell: 2000
"""


def log_times(path, pattern):
    out = []
    for line in open(path, errors="replace"):
        if re.search(pattern, line):
            stamp = line[1:24]
            out.append(datetime.strptime(stamp, "%Y-%m-%d %H:%M:%S.%f").timestamp())
    return out


def test(c):
    c.start_coordinator()
    workers = [c.start_worker("w0"), c.start_worker("w1")]
    c.wait_workers(2)
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep, "--cells-per-job", "2")
    kills = []
    n = 2
    while True:
        state, pct = c.status(sid)
        if state != "running":
            break
        time.sleep(1.5)
        if c.status(sid)[0] != "running":
            break
        victim = workers.pop(0)
        kills.append(time.time())
        victim.kill()  # SIGKILL: no goodbye, only the lease tells
        workers.append(c.start_worker(f"w{n}"))
        n += 1
    check(len(kills) >= 3, f"the sweep ended after {len(kills)} kills: make it longer")
    w = c.watch(sid)
    check(w.returncode == 0, f"watch exited {w.returncode}: {w.stdout}{w.stderr}")
    lost = log_times(c.coordinator.log_path, r"lost \(liveliness lost\): re-issuing")
    check(len(lost) >= len(kills) - 1, f"{len(kills)} kills but {len(lost)} losses logged")
    delays = []
    for k in kills:
        after = [t - k for t in lost if t >= k - 0.05]
        if after:
            delays.append(min(after))
    worst = max(delays)
    # Lease 0.5 s, then the coordinator's next step: within ~1 s of the lease expiring.
    check(worst < 1.6, f"re-issue took {worst:.2f} s after a kill (delays {delays})")
    print(f"ok   {len(kills)} workers killed; re-issued after {min(delays):.2f}-{worst:.2f} s "
          f"(lease 0.5 s)")
    m = c.metrics()
    check(m["perch_jobs_reissued_total"] >= 1, "nothing re-issued")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope differs from perch run")
    check(cells_exact(f"{dist}/envelope.json", 2000), "per-cell n is not exact")
    jobs = c.db_query("SELECT COUNT(*) FROM results WHERE sweep_id = ?", sid)[0][0]
    total = c.db_query("SELECT jobs_total FROM sweeps WHERE sweep_id = ?", sid)[0][0]
    check(jobs == total, f"{jobs} results for {total} jobs")
    print(f"ok   envelope identical to perch run; {int(m['perch_jobs_reissued_total'])} jobs re-issued, "
          f"{int(m['perch_results_duplicate_total'])} duplicates not counted")


if __name__ == "__main__":
    main(test, "worker-death", 32)

"""`perch workers` shows each worker's recent rate, not a lifetime average. A worker idles
for 10 s after it starts, then runs a sweep alone (one thread; 604,800 trajectories: about
15 s on an idle machine, a minute under a load of 12; 200 samples per cell took 3.6 s idle,
too short to sample): while the sweep runs,
the traj/s shown is within a factor of 1.5 of the rate its results arrive at in the store
over the last 2 s (received_ms; a lifetime average, diluted by the idle start, would be
0.2-0.6 of it over such a sweep); 5 s after the sweep ended the rate shown has fallen below a tenth of that (a
lifetime average would stay where it was)."""

import re
import time

from harness import check, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: worker-rate
samples_per_cell: 800
"""


def shown(c):
    """The traj/s column of w1's row in `perch workers`."""
    out = c.perch("workers").stdout
    row = next(l for l in out.splitlines() if l.startswith("w1 "))
    return float(row.split()[-2])


def stored_rate(c, sid, window_ms=2000):
    """Trajectories stored per second over the last window_ms (by received_ms)."""
    last = c.db_query("SELECT MAX(received_ms) FROM results WHERE sweep_id = ?", sid)[0][0]
    if last is None:
        return 0.0
    n = c.db_query("SELECT COALESCE(SUM(trajectories), 0) FROM results WHERE sweep_id = ? "
                   "AND received_ms > ?", sid, last - window_ms)[0][0]
    return n * 1000.0 / window_ms


def test(c):
    c.start_coordinator()
    c.start_worker("w1")
    c.wait_workers(1)
    time.sleep(10)  # idle: a lifetime average would count these seconds
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep)
    pairs = []
    started = time.time()
    while time.time() - started < 180:
        state = c.db_query("SELECT state FROM sweeps WHERE sweep_id = ?", sid)[0][0]
        if state != "running":
            break
        if time.time() - started >= 3:  # the smoothing (0.3 per 0.5 s) has caught up
            real = stored_rate(c, sid)
            rate = shown(c)
            if real > 0:
                pairs.append((rate, real))
        time.sleep(0.5)
    w = c.watch(sid)
    check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
    check(len(pairs) >= 3, f"the sweep was too short to compare rates: {pairs}")
    ratios = [s / r for s, r in pairs]
    mid = sorted(ratios)[len(ratios) // 2]
    check(1 / 1.5 <= mid <= 1.5, f"perch workers shows {pairs} (shown, stored traj/s): median ratio {mid:.2f}")
    trajectories = c.db_query("SELECT SUM(trajectories) FROM results WHERE sweep_id = ?", sid)[0][0]
    print(f"ok   during the sweep perch workers shows {pairs[len(pairs) // 2][0]:.0f} traj/s, the store "
          f"receives {pairs[len(pairs) // 2][1]:.0f} (median ratio {mid:.2f} over {len(pairs)} samples; "
          f"{trajectories} trajectories)")
    peak = max(s for s, _ in pairs)
    time.sleep(5)
    after = shown(c)
    check(after < 0.1 * peak, f"5 s after the sweep perch workers still shows {after:.0f} traj/s "
          f"(peak {peak:.0f}): not a recent rate")
    print(f"ok   5 s after the sweep it shows {after:.0f} traj/s (peak {peak:.0f})")


if __name__ == "__main__":
    main(test, "worker-rate", 49)

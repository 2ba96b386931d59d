"""Store failures: the database on a small filesystem of the test's own (tmpfs). When the
disk fills mid-sweep, and when the database is read-only, the coordinator
stops handing out work, refuses new sweeps with a clear error naming the cause, and keeps
the results it receives; when the database can be written again it stores them and the
sweep completes with the envelope of `perch run`: nothing lost, nothing counted twice."""

import os
import subprocess
import time

from harness import Failure, check, identical, cells_exact, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: store-failure
samples_per_cell: 40
"""


def mount(*args):
    subprocess.run(["mount"] + list(args), check=True, capture_output=True)


def test(c):
    mnt = os.path.join(c.tmp, "mnt")
    os.makedirs(mnt)
    mount("-t", "tmpfs", "-o", "size=320k", "tmpfs", mnt)
    try:
        c.start_coordinator(db=os.path.join(mnt, "perch.sqlite"))
        c.start_worker("w1")
        c.start_worker("w2")
        c.wait_workers(2)
        sweep = c.write_sweep("sweep.yaml", SWEEP)
        emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))

        # --- the disk fills ---------------------------------------------------------------
        sid = c.submit(sweep, "--cells-per-job", "1")
        c.wait_until("the store to fail", lambda: c.metrics()["perch_store_ok"] == 0, 60)
        r = c.perch("submit", sweep, check_rc=False)
        check(r.returncode != 0 and "disk is full" in r.stderr and "refused" in r.stderr, r.stderr)
        print(f"ok   disk full: new sweeps refused ({r.stderr.strip()[:110]}...)")
        done_then = c.metrics()["perch_jobs_completed_total"]
        time.sleep(1.5)
        check(c.metrics()["perch_jobs_completed_total"] == done_then, "results stored while full?")
        mount("-o", "remount,size=64m", mnt)
        w = c.watch(sid)
        check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
        check(c.metrics()["perch_store_ok"] == 1, "store not back")
        dist = c.envelope(sid, os.path.join(c.tmp, "d1"))
        check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "results lost or doubled")
        check(cells_exact(f"{dist}/envelope.json", 40), "per-cell n is not exact")
        print("ok   space freed: held results stored, sweep completed, envelope identical")

        # --- the database is read-only -----------------------------------------------------
        # (A mounted file system cannot be made read-only while files on it are open for
        # writing, so the coordinator is restarted on it: mid-run, SQLITE_READONLY takes
        # the same path as the full disk above.)
        c.coordinator.stop()
        mount("-o", "remount,ro", mnt)
        c.start_coordinator(db=os.path.join(mnt, "perch.sqlite"), name="coordinator-ro")
        m = c.metrics()
        check(m["perch_store_ok"] == 0, "read-only store reported writable")
        r = c.perch("submit", sweep, check_rc=False)
        check(r.returncode != 0 and "read-only" in r.stderr and "refused" in r.stderr, r.stderr)
        print(f"ok   read-only database: new sweeps refused ({r.stderr.strip()[:100]}...)")
        state, pct = c.status(sid)
        check(state == "complete" and pct == 100, f"{state} {pct}")
        dist = c.envelope(sid, os.path.join(c.tmp, "d2"))
        check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "read-only envelope differs")
        print("ok   read-only database still answers status and envelope queries")
        c.coordinator.stop()
        mount("-o", "remount,rw", mnt)
        c.start_coordinator(db=os.path.join(mnt, "perch.sqlite"), name="coordinator-rw")
        c.wait_workers(2)
        sid3 = c.submit(sweep)
        w = c.watch(sid3)
        check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
        print("ok   writable again: work accepted")
    finally:
        c.stop_all()
        subprocess.run(["umount", "-l", mnt], capture_output=True)


if __name__ == "__main__":
    main(test, "store-failure", 36)

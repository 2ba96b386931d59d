"""`perch-coordinator --db DB --backup FILE` with real processes: backups of a coordinator's
database taken while a sweep runs are whole SQLite files (integrity_check ok) holding a
consistent prefix of the results (per-cell totals = the stored results, done jobs = result
rows, every stored result also in the live database, unchanged); a coordinator started on a
backup resumes the sweep and finishes it with the envelope of `perch run`. Failures exit
non-zero naming the file and leave nothing behind."""

import os
import shutil
import sqlite3
import subprocess
import time

from deploylib import harness
from harness import check, identical, cells_exact

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: backup
samples_per_cell: 40
"""


def backup(c, db, dest):
    return subprocess.run([f"{c.bin}/perch-coordinator", "--db", db, "--backup", dest],
                          capture_output=True, text=True, timeout=120)


def check_backup(path, live_db):
    """Returns the number of results in the backup after checking it is consistent."""
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        check(con.execute("PRAGMA integrity_check").fetchall() == [("ok",)], f"{path}: integrity_check")
        check(con.execute("PRAGMA journal_mode").fetchone()[0] == "delete",
              f"{path}: not a self-contained file (journal mode)")
        total = 0
        for sid, jobs_total in con.execute("SELECT sweep_id, jobs_total FROM sweeps").fetchall():
            njobs = con.execute("SELECT COUNT(*) FROM jobs WHERE sweep_id = ?", (sid,)).fetchone()[0]
            check(njobs == jobs_total, f"{path}: sweep says {jobs_total} jobs, {njobs} stored")
            nres, ntraj = con.execute("SELECT COUNT(*), COALESCE(SUM(trajectories), 0) FROM results "
                                      "WHERE sweep_id = ?", (sid,)).fetchone()
            done = con.execute("SELECT COUNT(*) FROM jobs WHERE sweep_id = ? AND done = 1", (sid,)).fetchone()[0]
            ncell = con.execute("SELECT COALESCE(SUM(n), 0) FROM cells WHERE sweep_id = ?", (sid,)).fetchone()[0]
            check(done == nres, f"{path}: {done} jobs done but {nres} result rows")
            check(ncell == ntraj, f"{path}: cells count {ncell} trajectories, results {ntraj}")
            total += nres
        rows = con.execute("SELECT sweep_id, job_id, trajectories, cells FROM results").fetchall()
    finally:
        con.close()
    live = sqlite3.connect(f"file:{live_db}?mode=ro", uri=True, timeout=10)
    try:
        for sid, job, n, cells in rows:
            r = live.execute("SELECT trajectories, cells FROM results WHERE sweep_id = ? AND job_id = ?",
                             (sid, job)).fetchone()
            check(r == (n, cells), f"{path}: result {sid}/{job} is not the live database's")
    finally:
        live.close()
    return total


def test(c):
    c.start_coordinator()
    live = c.db
    c.start_worker("w1", threads=1)
    c.wait_workers(1)
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep)
    jobs_total = c.db_query("SELECT COUNT(*) FROM jobs WHERE sweep_id = ?", sid)[0][0]
    count = lambda: c.db_query("SELECT COUNT(*) FROM results WHERE sweep_id = ?", sid)[0][0]

    c.wait_until("a few results", lambda: count() >= 3, timeout=120)
    b1 = os.path.join(c.tmp, "backup-1.sqlite")
    r = backup(c, live, b1)
    check(r.returncode == 0, f"--backup exited {r.returncode}: {r.stderr}")
    check(b1 in r.stdout, f"--backup did not say where it wrote: {r.stdout!r}")
    n1 = check_backup(b1, live)
    check(0 < n1 < jobs_total, f"backup 1 has {n1} of {jobs_total} results: not mid-sweep")
    check(not os.path.exists(b1 + "-wal") and not os.path.exists(b1 + ".partial"), "files left beside the backup")
    check(c.coordinator.alive(), "the coordinator died during the backup")

    c.wait_until("more results", lambda: count() >= n1 + 3, timeout=120)
    b2 = os.path.join(c.tmp, "backup-2.sqlite")
    r = backup(c, live, b2)
    check(r.returncode == 0, f"--backup exited {r.returncode}: {r.stderr}")
    n2 = check_backup(b2, live)
    check(n1 < n2 <= jobs_total, f"backup 2 has {n2} results, backup 1 {n1}")
    print(f"ok   two backups mid-sweep: {n1} and {n2} of {jobs_total} results, consistent, integrity ok")

    # Failures name the file, exit non-zero and leave nothing behind.
    missing_dir = os.path.join(c.tmp, "no-such-dir", "copy.sqlite")
    r = backup(c, live, missing_dir)
    check(r.returncode != 0 and missing_dir in r.stderr, f"to a missing dir: {r.returncode} {r.stderr!r}")
    check(not os.path.exists(os.path.dirname(missing_dir)), "a missing directory was created")
    no_db = os.path.join(c.tmp, "nothing.sqlite")
    r = backup(c, no_db, os.path.join(c.tmp, "x.sqlite"))
    check(r.returncode != 0 and no_db in r.stderr, f"of a missing db: {r.returncode} {r.stderr!r}")
    check(not os.path.exists(no_db), "--backup created the database it was asked to copy")
    r = backup(c, live, live)
    check(r.returncode != 0 and "overwrite the database itself" in r.stderr, f"onto itself: {r.stderr!r}")
    other = os.path.join(c.tmp, "other.sqlite")
    sqlite3.connect(other).execute("CREATE TABLE t (x)").connection.commit()
    r = backup(c, other, os.path.join(c.tmp, "y.sqlite"))
    check(r.returncode != 0 and "not a Perch database" in r.stderr, f"of a non-Perch db: {r.stderr!r}")
    check(not os.path.exists(os.path.join(c.tmp, "y.sqlite")), "a failed backup left its file")
    print("ok   failed backups exit non-zero, name the file, leave nothing")

    # Restore: stop the coordinator, start one on (a copy of) the first backup; it resumes
    # the sweep, redoes only what the backup lacks, and ends with the envelope of perch run.
    c.coordinator.stop()
    # A stopped coordinator's database (no -wal/-shm left) backs up too.
    b3 = os.path.join(c.tmp, "backup-3.sqlite")
    r = backup(c, live, b3)
    check(r.returncode == 0 and check_backup(b3, live) >= n2, f"backup of a stopped db: {r.stderr}")
    restored = os.path.join(c.tmp, "restored.sqlite")
    shutil.copy(b1, restored)
    c.start_coordinator(db=restored, name="restored-coordinator")
    w = c.watch(sid)
    check(w.returncode == 0, f"watch after restore exited {w.returncode}: {w.stdout}{w.stderr}")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "restored sweep's envelope differs from perch run")
    check(cells_exact(f"{dist}/envelope.json", 40), "restored sweep: cells not exact")
    check(backup(c, restored, os.path.join(c.tmp, "final.sqlite")).returncode == 0, "backup of the restored db")
    check(check_backup(os.path.join(c.tmp, "final.sqlite"), restored) == jobs_total, "final backup incomplete")
    print("ok   a coordinator on a backup resumes the sweep: envelope identical to perch run")


if __name__ == "__main__":
    harness.main(test, "deploy-backup", 51)

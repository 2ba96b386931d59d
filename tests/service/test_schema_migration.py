"""Schema migrations, each on a database written by the coordinator of the older schema.

1 -> 2 (now 1 -> 3) on a database written by the schema-1 coordinator
(tests/service/data/schema_v1.sqlite: a complete 8-cell sweep, written by perch-coordinator
at commit bb91c03 and copied with --backup; schema_v1_envelope.csv is `perch envelope` of it
then). A coordinator started on a copy migrates it: worker ids become the 16 hex digits of
the logs (TEXT, the same 64-bit value), the attempts that delivered the stored results read
`completed`, cells_view gives every cell's configuration and coordinates beside its counts
and means, and `perch envelope` gives the same data as before. A sweep run on the migrated
database is stored in the same forms.

2 -> 3 on tests/service/data/schema_v2.sqlite (a complete 8-cell sweep written by
perch-coordinator at main 986efe8, the last schema-2 code, copied with --backup;
schema_v2_envelope.csv is `perch envelope` of it then): the coordinator adds adaptive_rounds,
keeps every row, `perch envelope` writes the same envelope.csv byte for byte, and an adaptive
sweep then runs on the migrated database with its rounds stored."""

import os
import shutil

from harness import check, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: after-migration
samples_per_cell: 8
normal_velocity: {min: 0.5, max: 3.0, count: 4}
tangential_velocity: {min: 0.0, max: 0.5, count: 2}
"""


def data_rows(path):
    return [l for l in open(path) if not l.startswith("#")]


def cells(path):
    """The cells of an envelope.csv of any format version, on the columns both versions have
    (version 1: `#` provenance lines, `nan` for missing; version 2: a `cell` column, empty
    fields; ENVELOPE_FORMAT.md), values as text with missing values as ""."""
    import csv
    rows = list(csv.DictReader(data_rows(path)))
    return [{k: ("" if v == "nan" else v) for k, v in r.items() if k != "cell"} for r in rows]


def same_cells(a, b):
    """True when every cell agrees on every column both files have."""
    ca, cb = cells(a), cells(b)
    if len(ca) != len(cb):
        return False
    common = set(ca[0]) & set(cb[0]) if ca else set()
    return bool(common) and all(x[k] == y[k] for x, y in zip(ca, cb) for k in common)


def test(c):
    data = os.path.join(c.src, "tests", "service", "data")
    db = os.path.join(c.tmp, "old.sqlite")
    shutil.copy(os.path.join(data, "schema_v1.sqlite"), db)
    c.db = db
    old_ids = {r[0] for r in c.db_query("SELECT printf('%016x', worker_id) FROM results")}
    check(c.db_query("SELECT value FROM meta WHERE key = 'schema_version'")[0][0] == "1",
          "the fixture is not schema 1")
    c.start_coordinator(db=db)
    check(c.db_query("SELECT value FROM meta WHERE key = 'schema_version'")[0][0] == "3",
          "not migrated to schema 3")
    for table in ("attempts", "results"):
        rows = c.db_query(f"SELECT typeof(worker_id), worker_id FROM {table}")
        check(rows and all(t == "text" and len(w) == 16 for t, w in rows), f"{table}: {rows[:3]}")
    new_ids = {r[0] for r in c.db_query("SELECT worker_id FROM results")}
    check(new_ids == old_ids, f"worker ids changed value: {old_ids} -> {new_ids}")
    outcomes = c.db_query("SELECT outcome, COUNT(*) FROM attempts GROUP BY outcome")
    check(outcomes == [("completed", 2)], f"attempts by outcome after migration: {outcomes}")
    print(f"ok   migrated 1 -> 3: worker ids {sorted(new_ids)} as hex text, attempts {outcomes}")

    (sid,), = c.db_query("SELECT sweep_id FROM sweeps")
    out = os.path.join(c.tmp, "env")
    c.envelope(sid, out)
    # The fixture's envelope was written in envelope.csv format 1; the migrated database's is
    # format 2: the cells must agree on every column both have.
    check(same_cells(f"{out}/envelope.csv", os.path.join(data, "schema_v1_envelope.csv")),
          "perch envelope of the migrated database differs from before the migration")
    import csv
    env = list(csv.DictReader(data_rows(f"{out}/envelope.csv")))
    view = c.db_query("SELECT configuration, normal_velocity_m_s, tangential_velocity_m_s, n, "
                      "success, mean_peak_rebound_force_n FROM cells_view WHERE sweep_id = ? "
                      "ORDER BY cell", sid)
    check(len(view) == len(env) == 8, f"{len(view)} view rows, {len(env)} envelope rows")
    for v, e in zip(view, env):
        check(v[0] == e["configuration"] and abs(v[1] - float(e["normal_velocity_m_s"])) < 1e-6
              and abs(v[2] - float(e["tangential_velocity_m_s"])) < 1e-6
              and v[3] == int(e["n"]) and v[4] == int(e["success"]), f"view {v} vs envelope {e}")
        if e["mean_peak_rebound_force_n"]:
            check(abs(v[5] - float(e["mean_peak_rebound_force_n"])) < 1e-6,
                  f"mean force {v[5]} vs {e['mean_peak_rebound_force_n']}")
    print("ok   perch envelope unchanged; cells_view matches envelope.csv cell by cell")

    w = c.start_worker("w1")
    c.wait_workers(1)
    sid2 = c.submit(c.write_sweep("s.yaml", SWEEP))
    check(c.watch(sid2).returncode == 0, "sweep on the migrated database")
    ids = c.db_query("SELECT DISTINCT typeof(worker_id), length(worker_id) FROM attempts WHERE sweep_id = ?", sid2)
    check(ids == [("text", 16)], f"new attempts' worker ids: {ids}")
    outcomes = c.db_query("SELECT DISTINCT outcome FROM attempts WHERE sweep_id = ?", sid2)
    check(outcomes == [("completed",)], f"new attempts: {outcomes}")
    coords = c.db_query("SELECT COUNT(*) FROM cells_view WHERE sweep_id = ? AND configuration = 'vertical'", sid2)[0][0]
    check(coords == 8, f"{coords} cells with coordinates")
    log = open(c.coordinator.log_path).read()
    wid = [l for l in log.splitlines() if "worker w1 (" in l]
    check(wid and c.db_query("SELECT DISTINCT worker_id FROM attempts WHERE sweep_id = ?", sid2)[0][0] in wid[0],
          f"the log's worker id is not the stored one: {wid}")
    print("ok   a new sweep stores hex worker ids (as in the log), completed attempts, coordinates")
    w.stop()
    c.coordinator.stop()
    migrate_v2(c, data)


def migrate_v2(c, data):
    db = os.path.join(c.tmp, "v2.sqlite")
    shutil.copy(os.path.join(data, "schema_v2.sqlite"), db)
    c.db = db
    check(c.db_query("SELECT value FROM meta WHERE key = 'schema_version'")[0][0] == "2",
          "the fixture is not schema 2")
    tables = ("sweeps", "jobs", "attempts", "results", "cells", "cell_coords")
    before = {t: c.db_query(f"SELECT * FROM {t} ORDER BY 1, 2") for t in tables}
    c.start_coordinator(db=db, name="coordinator-v2")
    check(c.db_query("SELECT value FROM meta WHERE key = 'schema_version'")[0][0] == "3",
          "not migrated to schema 3")
    check(c.db_query("SELECT COUNT(*) FROM adaptive_rounds")[0][0] == 0, "adaptive_rounds not empty")
    after = {t: c.db_query(f"SELECT * FROM {t} ORDER BY 1, 2") for t in tables}
    for t in tables:
        # attempts of the fixture's epoch are closed at start; every other row is as it was
        if t != "attempts":
            check(after[t] == before[t], f"{t} changed in the migration")
    (sid,), = c.db_query("SELECT sweep_id FROM sweeps")
    out = os.path.join(c.tmp, "env-v2")
    c.envelope(sid, out)
    check(open(f"{out}/envelope.csv").read() == open(os.path.join(data, "schema_v2_envelope.csv")).read(),
          "perch envelope of the migrated schema-2 database differs from before")
    print("ok   migrated 2 -> 3: adaptive_rounds added, rows kept, envelope.csv byte-identical")
    c.start_worker("w-v2")
    c.wait_workers(1)
    adaptive = SWEEP.replace("samples_per_cell: 8", "adaptive: {min_samples: 5, max_samples: 20, depth: 1}")
    sid2 = c.submit(c.write_sweep("a.yaml", adaptive))
    check(c.watch(sid2).returncode == 0, "adaptive sweep on the migrated database")
    rounds = c.db_query("SELECT COUNT(*) FROM adaptive_rounds WHERE sweep_id = ?", sid2)[0][0]
    check(rounds >= 2, f"{rounds} rounds stored")
    print(f"ok   an adaptive sweep on the migrated database: {rounds} rounds stored")


if __name__ == "__main__":
    main(test, "schema-migration", 43)

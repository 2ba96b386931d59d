"""Results bound to their writer: an impostor on the plain DDS domain reads every worker's
assignments (nothing stops it from subscribing to partition "w-*") and copies them into
results in the holders' names (worker id, frame key and frame sender all the holder's,
every cell "success"). The coordinator refuses each one because it was not written by the
participant whose status announced that worker, counts it
(perch_rejected_messages_total{reason="forged_result"}), stores the honest results, and the
envelope is byte-identical to `perch run`."""

import os
import subprocess

from harness import check, identical, cells_exact, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: forged-result
samples_per_cell: 300
normal_velocity: {min: 0.2, max: 3.7, count: 12}
tangential_velocity: {min: 0.0, max: 1.0, count: 4}
"""
FORGED = 6


def test(c):
    c.start_coordinator()
    c.start_worker("w1")
    c.start_worker("w2")
    c.wait_workers(2)
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    # The impostor listens before the sweep exists, so it copies the first assignments
    # (each job takes the honest worker about a second: the forgery arrives first).
    inj = subprocess.Popen([f"{c.bin}/perch-dds-inject", "--domain", str(c.domain), "--forge",
                            str(FORGED)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, env=c.env)
    sid = c.submit(sweep)
    out, err = inj.communicate(timeout=60)
    check(inj.returncode == 0 and f"forged {FORGED}" in out, f"impostor: {out} {err}")
    w = c.watch(sid)
    check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
    m = c.metrics()
    refused = m.get('perch_rejected_messages_total{reason="forged_result"}', 0)
    check(refused >= FORGED, f"{FORGED} forged results sent, {refused} refused as forged")
    print(f"ok   {FORGED} results copied from other workers' assignments refused as forged_result")
    stored = c.db_query("SELECT COUNT(*) FROM results WHERE sweep_id = ?", sid)[0][0]
    total = c.db_query("SELECT jobs_total FROM sweeps WHERE sweep_id = ?", sid)[0][0]
    check(stored == total, f"{stored} of {total} jobs stored")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"),
          "envelope differs from perch run: a forged result was stored")
    check(cells_exact(f"{dist}/envelope.json", 300), "per-cell n is not exact")
    print("ok   honest results stored, envelope identical to perch run")


if __name__ == "__main__":
    main(test, "forged-result", 39)

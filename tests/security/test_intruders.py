"""Participants without a valid identity get nothing from a secured service and put nothing
in it. While a secured sweep runs, three intruders (perch-sec-probe) subscribe to every
Perch topic (assignments of every worker partition too), announce themselves as workers and
publish forged results for the sweep's last job:
  * plain: no security at all (deploy/cyclonedds/loopback.xml);
  * rogue: a certificate of another CA, with the same subject as our worker-1 and
    permissions (signed by its own CA) granting everything;
  * forged: our CA's client-1 identity with permissions granting everything, signed by the
    other CA.
None of them receives a single sample (no epoch, sweep spec or assignment), none of their
writers matches the coordinator's readers, the coordinator never counts them as workers,
perch_rejected_messages_total does not move (nothing reached it to reject), every stored
result comes from worker-1 and the envelope is perch run's. A client with tampered
permissions cannot even create its participant, and a plain `perch status` finds no
coordinator. Control: the same probe against a plain coordinator reads sweeps and
assignments and has its forged results counted as rejected, so the zeros above mean
something."""

import json
import os
import re
import shutil
import time
import urllib.request

from seclib import (Failure, check, config, finish_probe, harness, make_pki, plain_config,
                    probe, rejected, start_probe, stored)

SAMPLES = 300
SWEEP = f"""extends: $SRC/client/examples/vertical-wall.yaml
name: intruders
samples_per_cell: {SAMPLES}
"""
EVERYTHING = ("perch_coordinator perch_sweeps perch_assignments perch_assignments@w-* "
              "perch_assignments@w/* perch_worker_status perch_results perch_results@r* "
              "perch_requests perch_replies")


def forged_identity(c, pki, rogue):
    """client-1 of our CA with the other CA's all-granting permissions for the same subject."""
    d = os.path.join(c.tmp, "forged")
    os.makedirs(d)
    ours, theirs = f"{pki}/identities/client-1", f"{rogue}/identities/client-1"
    for f in ("cert.pem", "key.pem", "ca.pem", "crl.pem"):
        shutil.copy(f"{ours}/{f}", d)
    shutil.copy(f"{theirs}/permissions.p7s", d)
    shutil.copy(f"{theirs}/governance.p7s", d)
    shutil.copy(f"{theirs}/ca.pem", f"{d}/permissions-ca.pem")
    text = open(f"{ours}/cyclonedds.xml").read().replace(ours, d)
    text = text.replace(f"<PermissionsCA>file:{d}/ca.pem", f"<PermissionsCA>file:{d}/permissions-ca.pem")
    check("permissions-ca.pem" in text, "forged config")
    with open(f"{d}/cyclonedds.xml", "w") as f:
        f.write(text)
    return f"{d}/cyclonedds.xml"


def tampered_identity(c, pki):
    """client-1 whose permissions were edited to publish results (the signature breaks)."""
    src = f"{pki}/identities/client-1"
    d = os.path.join(c.tmp, "tampered")
    shutil.copytree(src, d)
    p7s = open(f"{d}/permissions.p7s").read()
    check("<topic>perch_requests</topic>" in p7s, "permissions.p7s is not S/MIME text")
    with open(f"{d}/permissions.p7s", "w") as f:
        f.write(p7s.replace("<topic>perch_requests</topic>", "<topic>perch_results</topic>", 1))
    text = open(f"{src}/cyclonedds.xml").read().replace(src, d)
    with open(f"{d}/cyclonedds.xml", "w") as f:
        f.write(text)
    return f"{d}/cyclonedds.xml"


def check_locked_out(name, r):
    check(r["created"], f"{name}: its participant was not even created: {r}")
    got = {k: v for k, v in r["received"].items() if v}
    check(not got, f"{name} received samples: {got}")
    check(r["published"].get("perch_results", 0) >= 10 and r["publish_errors"] == 0,
          f"{name} did not manage to publish locally (the test proves nothing): {r}")


def test(c):
    pki = make_pki(c, "pki", "--workers", "worker-1", "--clients", "client-1")
    # Another CA: same organisation and names, all rights in its own permissions.
    rogue = make_pki(c, "rogue", "--workers", "worker-1", "--clients", "client-1")
    make_pki(c, "rogue", "--add", "worker", "worker-1", "--publish", EVERYTHING, "--subscribe", EVERYTHING)
    make_pki(c, "rogue", "--add", "client", "client-1", "--publish", EVERYTHING, "--subscribe", EVERYTHING)
    intruders = {"plain": plain_config(c), "rogue": config(rogue, "worker-1"),
                 "forged": forged_identity(c, pki, rogue)}
    client = config(pki, "client-1")

    c.start_coordinator(config=config(pki, "coordinator"))
    c.start_worker("worker-1", config=config(pki, "worker-1"))
    c.wait_workers(1)
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = c.submit(sweep, config=client)
    m0 = c.metrics()
    procs = {name: start_probe(c, cfg, "--sweep", sid, "--first-cell", "752", "--cells", "4",
                               "--samples", str(SAMPLES), "--seconds", "6", "--forge", "40")
             for name, cfg in intruders.items()}
    alive = []
    while any(p.poll() is None for p in procs.values()):
        alive.append(c.metrics().get("perch_workers_alive", 0))
        time.sleep(0.25)
    reports = {name: finish_probe(p) for name, p in procs.items()}
    m1 = c.metrics()  # before any client of ours asks anything again
    for name, r in reports.items():
        check_locked_out(name, r)
    check(max(alive) == 1, f"an intruder was counted as a worker: workers alive {sorted(set(alive))}")
    # Their status requests are well-formed: one that arrived would have been answered.
    check(m1["perch_requests_total"] == m0["perch_requests_total"],
          f"the coordinator handled intruders' requests: {m0['perch_requests_total']} -> "
          f"{m1['perch_requests_total']}")
    check(rejected(m1) == rejected(m0) == 0, f"rejected messages moved: {rejected(m0)} -> {rejected(m1)}")
    sent = {n: r["published"].get("perch_results", 0) for n, r in reports.items()}
    asked = sum(r["published"].get("perch_requests", 0) for r in reports.values())
    # What Cyclone refused. In a handshake only the replier checks the other's certificate
    # and logs it, and which side replies depends on the GUIDs: look at both sides (our
    # coordinator and worker, the intruder). A participant without security is not answered
    # at all (allow_unauthenticated_participants false) and leaves no line.
    ours = c.coordinator.tail(100000) + "\n" + c.procs[1].tail(100000)
    refusals = {name: _refusals(ours, reports[name]["stderr"], kind)
                for name, kind in (("rogue", "certificate"), ("forged", "permissions"))}
    check(all(refusals.values()), f"Cyclone logged no refusal of an intruder: {refusals}")
    running, pct = c.status(sid, config=client)
    print(f"ok   3 intruders ran 6 s during the sweep ({running} {pct:.0f}% after them): 0 samples "
          f"received; forged results published {sent}, {asked} status requests: the coordinator "
          f"handled 0 requests, rejected 0 messages, never counted them as workers; Cyclone "
          f"logged refusals {refusals}")

    tampered = probe(c, tampered_identity(c, pki), "--seconds", "1")
    check(not tampered["created"] and tampered["rc"] == 1, f"tampered permissions: {tampered}")
    check("DDS Security refused this identity" in tampered["error"], tampered["error"])
    print("ok   tampered permissions: the participant cannot be created")

    r = c.perch("status", config=plain_config(c), check_rc=False, timeout=60)
    check(r.returncode == 1 and "no coordinator answered" in r.stderr, f"{r.returncode} {r.stderr}")
    print("ok   a plain client finds no coordinator")

    w = c.watch(sid, config=client)
    check(w.returncode == 0, f"watch: {w.returncode} {w.stdout}")
    m = c.metrics()
    check(rejected(m) == 0, f"rejected messages: {rejected(m)}")
    check(m["perch_results_duplicate_total"] == 0, str(m))
    jobs = 756 // 4
    check(m["perch_jobs_completed_total"] == jobs, f"jobs completed {m['perch_jobs_completed_total']}")
    check(stored(c, sid) == (jobs, 756 * SAMPLES), f"results table: {stored(c, sid)}")
    senders = c.db_query("SELECT DISTINCT worker_id FROM results WHERE sweep_id = ?", sid)
    check(len(senders) == 1, f"results stored from {len(senders)} workers")
    r = c.perch("workers", config=client)
    check("worker-1" in r.stdout and "intruder" not in r.stdout, r.stdout)
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"), config=client)
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(harness.identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "an intruder's result was stored")
    check(harness.cells_exact(f"{dist}/envelope.json", SAMPLES), "per-cell n is not exact")
    print(f"ok   nothing stored from intruders: rejected messages 0 -> 0, {jobs} results all from "
          "worker-1, envelope identical to perch run")

    # Control: the same probe against a plain coordinator and worker on this domain.
    port = 19067  # (metrics ports of the security tests: 19060-19069)
    c.start("plain-coordinator", [f"{c.bin}/perch-coordinator", "--db", os.path.join(c.tmp, "plain.sqlite"),
                                  "--metrics-port", str(port)], config=plain_config(c))
    c.start("plain-worker", [f"{c.bin}/perch-worker", "--threads", "1", "--name", "plain-w"],
            config=plain_config(c))

    def plain_metrics():
        text = urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=2).read().decode()
        return {k: float(v) for k, v in (l.rsplit(" ", 1) for l in text.splitlines()
                                         if l.strip() and not l.startswith("#"))}

    c.wait_until("plain coordinator and worker", lambda: _try(plain_metrics).get("perch_workers_alive", 0) >= 1, 30)
    psid = c.perch("submit", sweep, config=plain_config(c)).stdout.strip()
    before = plain_metrics()["perch_requests_total"]
    r = probe(c, plain_config(c), "--sweep", psid, "--first-cell", "752", "--cells", "4",
              "--samples", str(SAMPLES), "--seconds", "4", "--forge", "40")
    check(r["received"]["perch_coordinator"] >= 1 and r["received"]["perch_sweeps"] >= 1
          and r["received"]["perch_assignments"] >= 1,
          f"control probe saw too little of a plain service: {r}")
    pm = c.wait_until("rejections counted", lambda: (lambda m: m if rejected(m) > 0 else None)(plain_metrics()), 10)
    check(pm["perch_requests_total"] - before >= r["published"]["perch_requests"] - 1,
          f"the plain coordinator handled {pm['perch_requests_total'] - before} of the probe's "
          f"{r['published']['perch_requests']} requests")
    reasons = {k: int(v) for k, v in pm.items() if k.startswith("perch_rejected") and "all" not in k}
    print(f"ok   control: against a plain coordinator the probe reads {json.dumps(r['received'])}, "
          f"{int(rejected(pm))} of its messages are rejected ({reasons}), "
          f"{int(pm['perch_requests_total'] - before)} of its requests handled")
    c.perch("cancel", psid, config=plain_config(c))


# Cyclone 0.10's lines for a certificate of another CA ("Begin handshake reply failed:
# Certificate not valid: ... unable to get local issuer certificate") and for permissions
# signed by another CA ("Could not get remote participant ... permissions ... PKCS7_verify").
REFUSAL = {"certificate": re.compile(r"handshake.*failed.*(unable to get local issuer|Certificate not valid)"),
           "permissions": re.compile(r"remote participant .* permissions|PKCS7|not allowed")}


def _refusals(ours, theirs, kind):
    """Cyclone's refusal lines of one kind, in our processes' logs and the intruder's."""
    return sum(1 for line in (ours + "\n" + theirs).splitlines() if REFUSAL[kind].search(line))


def _try(f):
    try:
        return f()
    except Exception:  # noqa: BLE001 - not up yet
        return {}


if __name__ == "__main__":
    harness.main(test, "security-intruders", 61)

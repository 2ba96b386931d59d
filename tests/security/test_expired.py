"""Certificates outside their validity, or revoked, are refused. With a lab PKI
(deploy/security/make-lab-pki.sh), identities issued with --not-before/--not-after:
  * worker-expired: valid for one day in 2020;
  * worker-future: valid only from 2099 (a clock set wrong, or a certificate issued early);
  * coordinator-expired and client-expired: the other two binaries get the same check;
  * worker-revoked: revoked with make-lab-pki.sh --revoke (the CRL every identity gets).
Each process refuses to start: participant creation fails, exit 1, Perch's message that DDS
Security refused the identity and Cyclone's line naming the reason. A copy of worker-revoked
made before the revocation (old CRL: a stolen identity directory) does start, but the
coordinator, which has the new CRL, never lets it in. Control: worker-expired re-issued
with a valid certificate (renewal) joins."""

import os
import shutil
import subprocess
import time
from types import SimpleNamespace

from seclib import check, config, harness, make_pki

OLD = ("--not-before", "20200101000000Z", "--not-after", "20200102000000Z")
FUTURE = ("--not-before", "20990101000000Z", "--not-after", "20991231000000Z")


EXPIRED = "Certificate not valid: error: certificate has expired"
REASON = {"worker-expired": EXPIRED, "worker-future": "certificate is not yet valid",
          "coordinator-expired": EXPIRED, "client-expired": EXPIRED,
          "worker-revoked": "certificate revoked"}


def refused(r, who):
    out = (r.stderr or "") + (r.stdout or "")
    check(r.returncode == 1, f"{who} with a bad certificate exited {r.returncode}:\n{out}")
    check("DDS participant" in out and "DDS Security refused this identity" in out,
          f"{who}: unclear message:\n{out}")
    # Cyclone's own line says which check failed, and whose certificate it is.
    check(REASON[who] in out and f"CN={who}" in out, f"{who}: Cyclone gave no reason:\n{out}")
    return next(l for l in out.splitlines() if REASON[who] in l)


def stale_copy(c, pki, name):
    """A copy of identity NAME as it is now (its CRL too), with its own configuration."""
    src = f"{pki}/identities/{name}"
    d = os.path.join(c.tmp, f"{name}-stale")
    shutil.copytree(src, d)
    with open(f"{d}/cyclonedds.xml", "w") as f:
        f.write(open(f"{src}/cyclonedds.xml").read().replace(src, d))
    return f"{d}/cyclonedds.xml"


def test(c):
    pki = make_pki(c, "pki", "--workers", "worker-1", "--clients", "client-1")
    make_pki(c, "pki", "--add", "worker", "worker-expired", *OLD)
    make_pki(c, "pki", "--add", "worker", "worker-future", *FUTURE)
    make_pki(c, "pki", "--add", "coordinator", "coordinator-expired", *OLD)
    make_pki(c, "pki", "--add", "client", "client-expired", *OLD)
    make_pki(c, "pki", "--add", "worker", "worker-revoked")
    stale = stale_copy(c, pki, "worker-revoked")
    make_pki(c, "pki", "--revoke", "worker-revoked")

    c.start_coordinator(config=config(pki, "coordinator"))
    for name in ("worker-expired", "worker-future", "worker-revoked"):
        p = c.start_worker(name, config=config(pki, name))
        p.popen.wait(60)
        p.log.flush()
        line = refused(SimpleNamespace(returncode=p.popen.returncode, stdout=p.tail(50), stderr=""), name)
        print(f"ok   {name} exits 1: {line.strip()[:300]}")

    # The stolen copy starts (its own CRL is old), the coordinator refuses its handshake.
    thief = c.start_worker("worker-revoked-stale", config=stale)
    time.sleep(6)
    check(thief.alive(), f"the stale copy of worker-revoked did not even start:\n{thief.tail()}")
    check(c.metrics().get("perch_workers_alive", 0) == 0, "a worker with a bad certificate joined")
    print("ok   a copy of worker-revoked with the old CRL runs 6 s: the coordinator never counts it")
    thief.stop()

    r = subprocess.run(
        [f"{c.bin}/perch-coordinator", "--db", f"{c.tmp}/other.sqlite", "--metrics-port",
         "19066", "--dds-config", config(pki, "coordinator-expired")],
        capture_output=True, text=True, env=c.env, timeout=60)
    print(f"ok   coordinator-expired exits 1: {refused(r, 'coordinator-expired').strip()[:200]}")
    r = c.perch("status", config=config(pki, "client-expired"), check_rc=False, timeout=60)
    print(f"ok   perch status with client-expired exits 1: {refused(r, 'client-expired').strip()[:200]}")

    # Renewal: the same name re-issued with a valid certificate is accepted.
    make_pki(c, "pki", "--add", "worker", "worker-expired")
    c.start_worker("worker-renewed", config=config(pki, "worker-expired"))
    c.wait_workers(1)
    r = c.perch("workers", config=config(pki, "client-1"))
    check("worker-renewed" in r.stdout, r.stdout)
    print("ok   control: worker-expired re-issued (make-lab-pki.sh --add) joins")


if __name__ == "__main__":
    harness.main(test, "security-expired", 63)

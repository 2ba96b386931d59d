"""Certificates outside their validity are refused before anything goes on the wire. With a
lab PKI (deploy/security/make-lab-pki.sh), identities issued with --not-before/--not-after:
  * worker-expired: valid for one day in 2020;
  * worker-future: valid only from 2099 (a clock set wrong, or a certificate issued early);
  * coordinator-expired and client-expired: the other two binaries get the same check.
Each process refuses to start: participant creation fails, exit 1, a message saying that DDS
Security refused the identity, and Cyclone's own line naming the reason (expired / not yet
valid). A secured coordinator meanwhile never counts a worker. Control: the same worker
name re-issued with a valid certificate (renewal) joins."""

import re
import subprocess
from types import SimpleNamespace

from seclib import check, config, harness, make_pki

OLD = ("--not-before", "20200101000000Z", "--not-after", "20200102000000Z")
FUTURE = ("--not-before", "20990101000000Z", "--not-after", "20991231000000Z")


def refused(r, who):
    out = (r.stderr or "") + (r.stdout or "")
    check(r.returncode == 1, f"{who} with a bad certificate exited {r.returncode}:\n{out}")
    check("DDS Security refused this identity" in out, f"{who}: unclear message:\n{out}")
    # Cyclone's authentication plugin says which check failed.
    check(re.search(r"expired|not yet valid|validity", out, re.I), f"{who}: no reason given:\n{out}")
    return out


def test(c):
    pki = make_pki(c, "pki", "--workers", "worker-1", "--clients", "client-1")
    make_pki(c, "pki", "--add", "worker", "worker-expired", *OLD)
    make_pki(c, "pki", "--add", "worker", "worker-future", *FUTURE)
    make_pki(c, "pki", "--add", "coordinator", "coordinator-expired", *OLD)
    make_pki(c, "pki", "--add", "client", "client-expired", *OLD)

    c.start_coordinator(config=config(pki, "coordinator"))
    for name in ("worker-expired", "worker-future"):
        p = c.start_worker(name, config=config(pki, name))
        p.popen.wait(60)
        p.log.flush()
        r = SimpleNamespace(returncode=p.popen.returncode, stdout=p.tail(50), stderr="")
        out = refused(r, name)
        line = next((l for l in out.splitlines() if "refused" in l), out.splitlines()[-1])
        print(f"ok   {name} exits 1: {line.strip()[:300]}")
    check(c.metrics().get("perch_workers_alive", 0) == 0, "a worker with a bad certificate joined")

    r = subprocess.run(
        [f"{c.bin}/perch-coordinator", "--db", f"{c.tmp}/other.sqlite", "--metrics-port",
         str(c.metrics_port + 1), "--dds-config", config(pki, "coordinator-expired")],
        capture_output=True, text=True, env=c.env, timeout=60)
    refused(r, "coordinator-expired")
    print("ok   coordinator-expired exits 1")
    r = c.perch("status", config=config(pki, "client-expired"), check_rc=False, timeout=60)
    refused(r, "client-expired")
    print("ok   perch status with client-expired exits 1")

    # Renewal: the same name re-issued with a valid certificate is accepted.
    make_pki(c, "pki", "--add", "worker", "worker-expired")
    c.start_worker("worker-renewed", config=config(pki, "worker-expired"))
    c.wait_workers(1)
    r = c.perch("workers", config=config(pki, "client-1"))
    check("worker-renewed" in r.stdout, r.stdout)
    print("ok   control: worker-expired re-issued (make-lab-pki.sh --add) joins")


if __name__ == "__main__":
    harness.main(test, "security-expired", 63)

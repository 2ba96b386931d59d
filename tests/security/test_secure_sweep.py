"""DDS Security end to end: a lab PKI from deploy/security/make-lab-pki.sh; a coordinator, a
worker and a client, each with its own identity (secure-loopback configuration), complete a
sweep whose envelope is byte-identical to `perch run`'s. What goes over loopback meanwhile
is captured: it is RTPS with no message kind or sweep id in clear and topic names only in
the permissions documents of the authentication handshake (a plain coordinator and client on
the same domain, captured the same way, show topic names and message kinds)."""

import os
import time

from seclib import (SMALL, LoopbackSniffer, check, config, harness, make_pki, plain_config,
                    rejected, stored)


def test(c):
    pki = make_pki(c, "pki", "--workers", "worker-1", "--clients", "client-1")
    coord, worker, client = (config(pki, n) for n in ("coordinator", "worker-1", "client-1"))

    sniffer = LoopbackSniffer(c.domain)
    c.start_coordinator(config=coord)
    c.start_worker("worker-1", config=worker)
    c.wait_workers(1)
    r = c.perch("workers", config=client)
    check("1 workers" in r.stdout or "1 worker" in r.stdout, r.stdout)
    check("worker-1" in r.stdout, r.stdout)
    print("ok   secured worker joined the secured coordinator; a secured client lists it")

    small = c.write_sweep("small.yaml", SMALL)
    sid = c.submit(small, config=client)
    w = c.watch(sid, config=client)
    check(w.returncode == 0 and "complete" in w.stdout, f"watch: {w.returncode} {w.stdout}")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"), config=client)
    captured = sniffer.stop()
    emb = c.run_embedded(small, os.path.join(c.tmp, "emb"))
    check(harness.identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"),
          "envelope.csv differs from perch run")
    check(harness.identical(f"{dist}/envelope.json", f"{emb}/envelope.json"), "envelope.json differs")
    check(harness.cells_exact(f"{dist}/envelope.json", 8), "per-cell n is not exactly the planned samples")
    check(stored(c, sid) == (27, 864), f"results table: {stored(c, sid)}")
    m = c.metrics()
    check(rejected(m) == 0, f"rejected messages: {m}")
    print("ok   secured sweep complete: envelope identical to perch run (27 jobs, 864 trajectories)")

    check(b"RTPS" in captured and len(captured) > 50_000,
          f"the sniffer saw {len(captured)} bytes of RTPS on domain {c.domain}")
    # Topic names do go over the wire in one place: the permissions documents, which the
    # authentication handshake carries in clear (DDS Security's PermissionsCredentialToken).
    # Anywhere else (discovery, data) they would mean the protection is off.
    for clear in (b"perch_results", b"perch_assignments"):
        outside = [i for i in _find_all(captured, clear) if captured[i - 7:i] != b"<topic>"]
        check(not outside, f"{clear!r} went over loopback in clear outside a permissions document: "
              f"{captured[max(0, outside[0] - 200):outside[0] + 100]!r}" if outside else "")
    for clear in (b"perch.v1.JobResult", b"perch.v1.Assignment", sid.encode()):
        i = captured.find(clear)
        check(i < 0, f"{clear!r} went over loopback in clear: {captured[max(0, i - 200):i + 100]!r}")
    print(f"ok   {len(captured)} bytes captured on loopback: no message kind or sweep id in clear, "
          "topic names only inside the handshake's permissions documents")

    # Control: the same capture of a plain coordinator and client shows them all.
    sniffer = LoopbackSniffer(c.domain)
    plain = c.start("plain-coordinator", [f"{c.bin}/perch-coordinator", "--db",
                                          os.path.join(c.tmp, "plain.sqlite")],
                    config=plain_config(c))
    time.sleep(1)
    r = c.perch("submit", small, config=plain_config(c), check_rc=False)
    time.sleep(1)
    plain.stop()
    clear = sniffer.stop()
    check(r.returncode == 0, f"plain submit: {r.returncode} {r.stderr}")
    check(b"perch_requests" in clear and b"perch.v1.ClientRequest" in clear,
          "the sniffer does not see plain traffic: the encryption check above proves nothing")
    print("ok   control: a plain coordinator's traffic shows topic names and message kinds")
    check(c.coordinator.alive(), "the secured coordinator died")


def _find_all(data, needle):
    i = data.find(needle)
    while i >= 0:
        yield i
        i = data.find(needle, i + 1)


if __name__ == "__main__":
    harness.main(test, "security-sweep", 60)

"""Helpers of the DDS Security tests: a lab PKI made with deploy/security/make-lab-pki.sh in
the test's temporary directory, identity configurations (loopback only, no multicast, peer
127.0.0.1: deploy/security/secure-loopback.xml.in), the probe (perch-sec-probe) and a
loopback sniffer that proves the traffic is encrypted. Python 3 standard library only; the
process harness is tests/service/harness.py."""

import json
import os
import socket
import struct
import subprocess
import sys
import threading

sys.path.insert(0, os.path.join(os.environ["PERCH_SRC"], "tests", "service"))
import harness  # noqa: E402  (the service tests' harness)
from harness import Failure, check  # noqa: E402,F401

SRC = os.environ["PERCH_SRC"]
PKI_SCRIPT = os.path.join(SRC, "deploy", "security", "make-lab-pki.sh")

# The small sweep of the service tests: 108 cells x 8 samples, 27 jobs of 4 cells.
SMALL = """extends: $SRC/client/examples/vertical-wall.yaml
name: secure-small
samples_per_cell: 8
normal_velocity: {min: 0.2, max: 3.6, count: 18}
tangential_velocity: {min: 0.0, max: 1.0, count: 6}
"""


def make_pki(c, name="pki", *args):
    """Runs make-lab-pki.sh OUTDIR ARGS in the cluster's directory; returns OUTDIR."""
    out = os.path.join(c.tmp, name)
    r = subprocess.run(["bash", PKI_SCRIPT, out] + list(args), capture_output=True, text=True,
                       timeout=120)
    if r.returncode != 0:
        raise Failure(f"make-lab-pki.sh {out} {' '.join(args)}: {r.returncode}\n{r.stderr}{r.stdout}")
    return out


def config(pki, name):
    """The Cyclone configuration of identity NAME (written by make-lab-pki.sh)."""
    path = os.path.join(pki, "identities", name, "cyclonedds.xml")
    check(os.path.exists(path), f"no identity {name} in {pki}")
    text = open(path).read()
    # The network rule of these tests: loopback only, no multicast, explicit peer.
    check('<NetworkInterface name="lo"/>' in text and "<AllowMulticast>false" in text
          and '<Peer address="127.0.0.1"/>' in text, f"{path} is not restricted to loopback")
    return path


def plain_config(c):
    """deploy/cyclonedds/loopback.xml: no security at all."""
    return os.path.join(SRC, "deploy", "cyclonedds", "loopback.xml")


def probe(c, cfg, *args, timeout=120):
    """Runs perch-sec-probe on the cluster's domain with configuration CFG; returns its JSON."""
    cmd = [f"{c.bin}/perch-sec-probe", "--domain", str(c.domain), "--dds-config", cfg] + list(args)
    r = subprocess.run(cmd, capture_output=True, text=True, env=c.env, timeout=timeout)
    lines = [l for l in r.stdout.splitlines() if l.startswith("{")]
    if not lines:
        raise Failure(f"probe {' '.join(args)} exited {r.returncode} without a report:\n{r.stderr}")
    out = json.loads(lines[-1])
    out["rc"] = r.returncode
    out["stderr"] = r.stderr
    return out


def start_probe(c, cfg, *args):
    """Starts perch-sec-probe in the background; finish_probe() reads its report."""
    cmd = [f"{c.bin}/perch-sec-probe", "--domain", str(c.domain), "--dds-config", cfg] + list(args)
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=c.env, preexec_fn=harness._die_with_parent)


def finish_probe(p, timeout=120):
    out, err = p.communicate(timeout=timeout)
    lines = [l for l in out.splitlines() if l.startswith("{")]
    if not lines:
        raise Failure(f"probe exited {p.returncode} without a report:\n{err}")
    r = json.loads(lines[-1])
    r["rc"] = p.returncode
    r["stderr"] = err
    return r


def rejected(m):
    """perch_rejected_messages_total over every reason (a client's exit, the NOT_ALIVE
    instance of its request key, is not counted: coordinator.cc ignores it)."""
    return sum(v for k, v in m.items() if k.startswith("perch_rejected_messages_total")
               and 'reason="all"' not in k)


def stored(c, sweep_id):
    return c.db_query("SELECT COUNT(*), COALESCE(SUM(trajectories), 0) FROM results "
                      "WHERE sweep_id = ?", sweep_id)[0]


def ddsi_ports(domain):
    """UDP ports of a DDS domain (RTPS defaults: PB 7400, DG 250, participant index < 60)."""
    base = 7400 + 250 * domain
    return base, base + 11 + 2 * 60


class LoopbackSniffer:
    """Captures the UDP payloads on `lo` whose destination port belongs to `domain` (raw
    AF_PACKET socket: needs root, like the service tests' network namespaces)."""

    def __init__(self, domain):
        self.lo, self.hi = ddsi_ports(domain)
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0800))
        self.sock.bind(("lo", 0))
        self.sock.settimeout(0.2)
        self.payloads = []
        self.bytes = 0
        self.stop_flag = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop_flag:
            try:
                frame = self.sock.recv(65535)
            except socket.timeout:
                continue
            except OSError:
                return
            ip = frame[14:]
            if len(ip) < 28 or ip[9] != 17:  # IPv4 UDP only
                continue
            ihl = (ip[0] & 0x0F) * 4
            dport = struct.unpack("!H", ip[ihl + 2:ihl + 4])[0]
            if self.lo <= dport <= self.hi:
                payload = ip[ihl + 8:]
                self.payloads.append(payload)
                self.bytes += len(payload)

    def stop(self):
        self.stop_flag = True
        self.thread.join(2)
        self.sock.close()
        return b"".join(self.payloads)

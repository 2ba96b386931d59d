"""The container entrypoint as real processes on loopback: deploy/docker/entrypoint.sh in
the coordinator role and in the worker role (two workers), with the Cyclone config it
writes from the environment (interface lo, peer 127.0.0.1, no multicast); a `perch` client
run through the entrypoint submits a small sweep and gets the envelope of `perch run` byte
for byte. Also: bad settings are refused with exit 2 naming the variable, and the worker
liveness check (peer-check.sh) notices a peer whose address changed."""

import os
import re
import subprocess
import xml.etree.ElementTree as ET

from deploylib import DEPLOY, harness
from api_client import request, wait_api
from harness import check, identical, cells_exact

ENTRY = os.path.join(DEPLOY, "docker", "entrypoint.sh")
NS = "{https://cdds.io/config}"
SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: entrypoint
samples_per_cell: 6
normal_velocity: {min: 0.4, max: 3.0, count: 14}
tangential_velocity: {min: 0.0, max: 0.8, count: 5}
"""


def entry_env(c, run_dir, **extra):
    env = dict(c.env)
    env.pop("PERCH_DDS_CONFIG", None)
    env.update({"PERCH_BIN_DIR": c.bin, "PERCH_RUN_DIR": run_dir, "PERCH_INTERFACE": "lo",
                "PERCH_PEERS": "127.0.0.1", "PERCH_DDS_DOMAIN": str(c.domain)})
    env.update(extra)
    return env


def start_via_entry(c, name, env, *args):
    p = harness.Proc(name, [ENTRY] + list(args), os.path.join(c.tmp, name + ".log"), env)
    c.procs.append(p)
    return p


def check_written_config(path):
    root = ET.parse(path).getroot()
    dom = root.find(f"{NS}Domain")
    check(dom.findtext(f"{NS}General/{NS}AllowMulticast") == "false", f"{path}: multicast not off")
    ifaces = dom.findall(f"{NS}General/{NS}Interfaces/{NS}NetworkInterface")
    check([i.get("name") for i in ifaces] == ["lo"], f"{path}: interfaces {[i.attrib for i in ifaces]}")
    check(dom.findtext(f"{NS}Discovery/{NS}ParticipantIndex") == "auto", f"{path}: ParticipantIndex")
    peers = [p.get("address") for p in dom.findall(f"{NS}Discovery/{NS}Peers/{NS}Peer")]
    check(peers == ["127.0.0.1"], f"{path}: peers {peers}")


def test(c):
    coord_dir = os.path.join(c.tmp, "coord-run")
    db = os.path.join(c.tmp, "state", "perch.sqlite")  # the entrypoint creates state/
    api_port = 20000 + c.domain
    env = entry_env(c, coord_dir, PERCH_DB=db, PERCH_METRICS_PORT=str(c.metrics_port),
                    PERCH_METRICS_ADDRESS="127.0.0.1", PERCH_LOG_JSON="1",
                    PERCH_API_PORT=str(api_port))
    c.coordinator = start_via_entry(c, "coordinator", env, "coordinator")
    c.wait_metrics()
    c.db = db
    # exec: the PID we started is the coordinator itself (signals from docker/kubelet reach it).
    exe = os.readlink(f"/proc/{c.coordinator.pid}/exe")
    check(exe.endswith("/perch-coordinator"), f"entrypoint did not exec the coordinator: {exe}")
    check_written_config(os.path.join(coord_dir, "cyclonedds.xml"))
    print("ok   coordinator via entrypoint: config written (lo, no multicast, peer 127.0.0.1), exec'd")
    # PERCH_API_PORT: the REST API on 127.0.0.1 (the default address), the token beside the
    # database, mode 0600.
    wait_api(api_port)
    info = request(api_port, "GET", "/api/v1").json()
    check(info["source"] == "coordinator" and not info["read_only"], f"/api/v1: {info}")
    listening = subprocess.run(["ss", "-Htln", f"sport = :{api_port}"], capture_output=True,
                               text=True).stdout.split()
    check(f"127.0.0.1:{api_port}" in listening, f"the API does not listen on 127.0.0.1 only: {listening}")
    token = db + ".api-token"
    check(os.path.isfile(token) and os.stat(token).st_mode & 0o777 == 0o600,
          f"{token}: missing or not mode 0600")
    print(f"ok   PERCH_API_PORT: API on 127.0.0.1:{api_port}, token beside the database (0600)")

    for i in (1, 2):
        wenv = entry_env(c, os.path.join(c.tmp, f"w{i}-run"), PERCH_ROLE="worker",
                         PERCH_THREADS="1", PERCH_WORKER_NAME=f"entry-w{i}")
        start_via_entry(c, f"w{i}", wenv)  # role from PERCH_ROLE, not an argument
    c.wait_workers(2)

    cenv = entry_env(c, os.path.join(c.tmp, "client-run"))
    def client(*args, timeout=300):
        r = subprocess.run([ENTRY, "perch"] + list(args), capture_output=True, text=True,
                           env=cenv, timeout=timeout)
        check(r.returncode == 0, f"perch {' '.join(args)} via entrypoint exited {r.returncode}: {r.stderr}")
        return r.stdout

    out = client("workers")
    check("entry-w1" in out and "entry-w2" in out, f"workers: {out}")
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    sid = client("submit", sweep).strip()
    check(re.fullmatch(r"\S+", sid) is not None, f"submit printed {sid!r}")
    client("watch", sid)
    dist = os.path.join(c.tmp, "dist")
    client("envelope", sid, "--out", dist)
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope.csv differs from perch run")
    check(cells_exact(f"{dist}/envelope.json", 6), "cells not exactly 6 samples each")
    stored = c.db_query("SELECT state FROM sweeps WHERE sweep_id = ?", sid)
    check(stored == [("complete",)], f"sweep in {db}: {stored}")
    log = open(c.coordinator.log_path).read()
    check('"process":"perch-coordinator"' in log, "PERCH_LOG_JSON=1 did not give JSON logs")
    print("ok   sweep through entrypoint coordinator + 2 workers + client = perch run, byte for byte")

    # Bad settings: exit 2, the message names the variable.
    def refused(envvars, args, needle):
        r = subprocess.run([ENTRY] + args, capture_output=True, text=True,
                           env=entry_env(c, os.path.join(c.tmp, "bad"), **envvars), timeout=30)
        check(r.returncode == 2 and needle in r.stderr, f"{envvars} {args}: rc {r.returncode} {r.stderr!r}")
    refused({"PERCH_ROLE": "boss"}, [], "PERCH_ROLE='boss'")
    refused({}, [], "no role")
    refused({"PERCH_PEERS": "good.host,bad<host"}, ["worker"], "PERCH_PEERS: 'bad<host'")
    refused({"PERCH_INTERFACE": "eth0\"/>"}, ["worker"], "PERCH_INTERFACE=")
    refused({"PERCH_DDS_DOMAIN": "300"}, ["worker"], "PERCH_DDS_DOMAIN='300'")
    refused({"PERCH_DDS_CONFIG": "/nonexistent/cyclonedds.xml"}, ["worker"], "/nonexistent/cyclonedds.xml")
    refused({"PERCH_PEERS": "no-such-host.invalid", "PERCH_WAIT_FOR_PEERS": "1"}, ["worker"],
            "peer 'no-such-host.invalid'")
    print("ok   bad settings refused with exit 2 naming the variable")

    # Liveness check of a worker: a recorded peer address that changed fails it.
    pc = os.path.join(DEPLOY, "docker", "peer-check.sh")
    rd = os.path.join(c.tmp, "w1-run")
    rec = open(os.path.join(rd, "peers.resolved")).read()
    check(rec.strip() == "127.0.0.1 127.0.0.1", f"peers.resolved: {rec!r}")
    ok = subprocess.run([pc], env={**cenv, "PERCH_RUN_DIR": rd}, capture_output=True, text=True)
    check(ok.returncode == 0, f"peer-check on an unchanged peer: {ok.returncode} {ok.stderr}")
    moved = os.path.join(c.tmp, "moved")
    os.makedirs(moved)
    with open(os.path.join(moved, "peers.resolved"), "w") as f:
        f.write("localhost 10.99.99.99\n")
    bad = subprocess.run([pc], env={**cenv, "PERCH_RUN_DIR": moved}, capture_output=True, text=True)
    check(bad.returncode == 1 and "moved from 10.99.99.99" in bad.stderr, f"peer-check: {bad.stderr!r}")
    print("ok   peer-check passes for a stable peer, fails for one that moved")


if __name__ == "__main__":
    harness.main(test, "deploy-entrypoint", 50)

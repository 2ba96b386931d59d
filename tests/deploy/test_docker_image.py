"""The image for real: deploy/docker/Dockerfile built by a real Docker engine (Debian's
dockerd, no bridge network: tests/deploy/dockerlib.py, which also makes the debian:bookworm
base with debootstrap when the engine lacks it) and run as a service on the host network
with the loopback Cyclone config, on a DDS domain and metrics port of this test's own:

- a coordinator container on a named volume, two worker containers and `perch` client
  containers complete a Fig. 9-style sweep (the three configurations) whose envelope.csv is
  byte-identical to the host's `perch run`, every job stored exactly once;
- the coordinator container is `docker stop`ped mid-sweep (it exits 0: SIGTERM reaches the
  coordinator as PID 1), nothing is stored while it is down, and a new coordinator container
  on the same volume finishes the sweep without redoing the stored jobs;
- the image's HEALTHCHECK says healthy for a serving coordinator, goes unhealthy while the
  coordinator is down (stopped with SIGSTOP inside its running container: it accepts no
  request) and healthy again once it runs;
- the image runs as its non-root user (uid 10001) and the coordinator's database files in
  the volume belong to it.

Fails (never skips) when docker cannot run. Prints the build time and the image size.
Only the containers, volume and dockerd this test started are removed or stopped."""

import os
import sqlite3
import subprocess
import time

from deploylib import SRC, harness  # first: puts tests/service (harness) on the path
import dockerlib
from dockerlib import docker
from harness import check, identical, cells_exact

TAG = os.environ.get("PERCH_DOCKER_TAG", "perch:test")
SWEEP = """extends: $SRC/client/examples/fig9-configurations.yaml
name: docker-fig9
samples_per_cell: 120
"""
HEALTH = ["--health-interval", "1s", "--health-timeout", "2s", "--health-retries", "2"]


def inspect(name, fmt):
    return docker("inspect", "-f", fmt, name).stdout.strip()


def health(name):
    r = docker("inspect", "-f", "{{if .State.Health}}{{.State.Health.Status}}{{end}}", name, check_rc=False)
    return r.stdout.strip() if r.returncode == 0 else "gone"


def test(c):
    prefix = f"perch-test-{os.getpid()}"
    volume = f"{prefix}-state"
    containers = []
    engine = dockerlib.Engine(c.tmp)
    shared = os.path.join(c.tmp, "shared")  # written by the image's user (uid 10001)
    os.makedirs(shared)
    os.chmod(shared, 0o1777)
    dds = ["-e", "PERCH_DDS_CONFIG=/etc/perch/cyclonedds/loopback.xml", "-e", f"PERCH_DDS_DOMAIN={c.domain}"]

    def run_detached(name, *args):
        containers.append(name)
        docker("run", "-d", "--name", name, "--network", "host", *dds, *args)

    def client(*args, timeout=300):
        r = docker("run", "--rm", "--network", "host", *dds, "-v", f"{shared}:{shared}",
                   "-v", f"{SRC}/client/examples:{SRC}/client/examples:ro", TAG, "perch", *args,
                   timeout=timeout, check_rc=False)
        check(r.returncode == 0, f"perch {' '.join(args)} in a container exited {r.returncode}: {r.stderr}")
        return r.stdout

    def coordinator(name):
        # The role as an argument (no PERCH_ROLE): the health check finds it from PID 1.
        run_detached(name, "-v", f"{volume}:/var/lib/perch", "-e", f"PERCH_METRICS_PORT={c.metrics_port}",
                     "-e", "PERCH_METRICS_ADDRESS=127.0.0.1", *HEALTH, TAG, "coordinator")
        c.wait_until(f"{name} healthy", lambda: health(name) == "healthy" or health(name) == "gone", 60, 0.2)
        check(health(name) == "healthy", f"{name}: {health(name)}\n{docker('logs', name).stderr[-3000:]}")

    try:
        engine.start()
        dockerlib.ensure_base(c.tmp)
        seconds = dockerlib.build_image(SRC, TAG, os.path.join(c.tmp, "build.log"))
        size = int(inspect(TAG, "{{.Size}}"))
        print(f"ok   image {TAG} built in {seconds:.0f} s, {size / 1e6:.1f} MB")
        check(inspect(TAG, "{{.Config.User}}") == "perch", "the image does not run as user perch")

        docker("volume", "create", volume)
        coordinator(f"{prefix}-coordinator-1")
        pid = inspect(f"{prefix}-coordinator-1", "{{.State.Pid}}")
        uids = [l.split()[1:] for l in open(f"/proc/{pid}/status") if l.startswith("Uid:")][0]
        check(set(uids) == {"10001"}, f"coordinator process runs with uids {uids}, not the image's user 10001")
        exe = os.path.basename(os.readlink(f"/proc/{pid}/exe"))
        check(exe == "perch-coordinator", f"PID 1 of the coordinator container is {exe}")
        mount = inspect(volume, "{{.Mountpoint}}")
        db = os.path.join(mount, "perch.sqlite")
        check(os.stat(db).st_uid == 10001, f"{db} belongs to uid {os.stat(db).st_uid}")
        print("ok   coordinator container healthy, runs as uid 10001 (PID 1 is perch-coordinator), "
              "database in the volume owned by it")

        for i in (1, 2):
            run_detached(f"{prefix}-worker-{i}", "-e", "PERCH_ROLE=worker", "-e", "PERCH_THREADS=1",
                         "-e", f"PERCH_WORKER_NAME={prefix}-w{i}", TAG)
        c.wait_workers(2, timeout=60)
        workers = client("workers")
        check(f"{prefix}-w1" in workers and f"{prefix}-w2" in workers, f"perch workers: {workers}")
        print("ok   two worker containers joined")

        sweep = os.path.join(shared, "sweep.yaml")
        with open(sweep, "w") as f:
            f.write(SWEEP.replace("$SRC", SRC))
        sid = client("submit", sweep).strip()

        def query(sql):
            con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=10)
            try:
                return con.execute(sql, (sid,)).fetchall()
            finally:
                con.close()

        total = query("SELECT jobs_total FROM sweeps WHERE sweep_id = ?")[0][0]
        stored = lambda: query("SELECT COUNT(*) FROM results WHERE sweep_id = ?")[0][0]
        c.wait_until("15% stored", lambda: stored() >= 0.15 * total, 300, 0.05)
        first = f"{prefix}-coordinator-1"
        docker("stop", "-t", "30", first, timeout=60)
        at_stop = stored()
        check(0 < at_stop < total, f"stopped with {at_stop} of {total} jobs stored: not mid-sweep")
        code = inspect(first, "{{.State.ExitCode}}")
        check(code == "0", f"docker stop: the coordinator exited {code}, not 0 (SIGTERM not handled?)")
        time.sleep(3)  # workers keep simulating; nobody stores while the coordinator is down
        check(stored() == at_stop, "results stored while the coordinator was stopped")
        print(f"ok   docker stop mid-sweep ({at_stop} of {total} jobs stored): exit 0, nothing stored while down")
        docker("rm", first)
        containers.remove(first)

        second = f"{prefix}-coordinator-2"
        coordinator(second)
        c.wait_until("stored grows after the restart", lambda: stored() > at_stop, 120, 0.1)
        print("ok   a new coordinator container on the same volume is healthy and resumes the sweep")

        docker("kill", "--signal", "STOP", second)
        c.wait_until(f"{second} unhealthy", lambda: health(second) == "unhealthy", 60, 0.2)
        check(inspect(second, "{{.State.Running}}") == "true", "the container stopped running")
        docker("kill", "--signal", "CONT", second)
        c.wait_until(f"{second} healthy again", lambda: health(second) == "healthy", 60, 0.2)
        print("ok   HEALTHCHECK: unhealthy while the coordinator is down (SIGSTOP), healthy once it runs")

        client("watch", sid, "--timeout", "600", timeout=660)
        dist = os.path.join(shared, "dist")
        client("envelope", sid, "--out", dist)
        emb = c.run_embedded(c.write_sweep("sweep-host.yaml", SWEEP), os.path.join(c.tmp, "emb"))
        check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"),
              "envelope.csv from the containers differs from the host's perch run")
        check(cells_exact(f"{dist}/envelope.json", 120), "cells not exactly 120 samples each")
        jobs = query("SELECT COUNT(*), COUNT(DISTINCT job_id) FROM results WHERE sweep_id = ?")[0]
        check(jobs == (total, total), f"results {jobs} for {total} jobs: not exactly once")
        check(query("SELECT state FROM sweeps WHERE sweep_id = ?") == [("complete",)], "sweep not complete")
        print(f"ok   sweep complete through the restart: envelope.csv = perch run byte for byte, "
              f"{total} jobs stored exactly once")
    except BaseException:
        for name in containers:
            r = docker("logs", "--tail", "30", name, check_rc=False)
            print(f"--- container {name} ---\n{r.stdout}{r.stderr}", flush=True)
        print(f"--- dockerd ---\n{engine.tail()}", flush=True)
        raise
    finally:
        for name in reversed(containers):
            docker("rm", "-f", name, check_rc=False, timeout=60)
        if dockerlib.answers():
            docker("volume", "rm", "-f", volume, check_rc=False)
        engine.stop()


if __name__ == "__main__":
    harness.main(test, "deploy-docker-image", 225)

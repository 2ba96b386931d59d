"""A real Docker engine for the image test (tests/deploy/test_docker_image.py).

Engine: Debian's dockerd started the one way the machines allow (no bridge network, no
iptables, no masquerading: containers use --network host or none), with a data root,
exec root, socket and pidfile of its own under $PERCH_DOCKER_ROOT (default
/var/lib/perch-test-docker), so it never clashes with another engine. A dockerd this module
started earlier and that still answers on that socket is reused (and left running);
otherwise one is started and stopped again, by its PID, when the test ends. The data root
persists: the base image and BuildKit's layer and ccache caches are reused by later runs.

Base image: debian:bookworm made from Debian's mirror with debootstrap (no image registry
is reachable), trimmed like Debian's -slim images (no documentation, translations, apt
lists or caches), when the engine does not have it yet.

Every call goes through Debian's docker client (/usr/bin/docker, the daemon's own version)
with DOCKER_HOST set to the socket; a missing or failing engine raises harness.Failure:
the test fails, it is never skipped."""

import os
import shutil
import signal
import subprocess
import time

from harness import Failure, check

ROOT = os.environ.get("PERCH_DOCKER_ROOT", "/var/lib/perch-test-docker")
RUN = os.environ.get("PERCH_DOCKER_RUN", "/run/perch-test-docker")
SOCKET = os.path.join(RUN, "docker.sock")
PIDFILE = os.path.join(RUN, "dockerd.pid")
DOCKERD = "/usr/sbin/dockerd"
DOCKER = "/usr/bin/docker"
MIRROR = os.environ.get("PERCH_DEBIAN_MIRROR", "http://deb.debian.org/debian")
BASE = "debian:bookworm"


def env():
    e = dict(os.environ)
    e["DOCKER_HOST"] = "unix://" + SOCKET
    e["DOCKER_BUILDKIT"] = "1"
    e.pop("DOCKER_CONTEXT", None)
    return e


def docker(*args, check_rc=True, timeout=300, input=None):
    """Runs `docker ARGS` against this module's engine; returns the CompletedProcess."""
    r = subprocess.run([DOCKER] + list(args), capture_output=True, text=True, env=env(),
                       timeout=timeout, input=input)
    if check_rc and r.returncode != 0:
        raise Failure(f"docker {' '.join(args)} exited {r.returncode}: {r.stderr.strip()}{r.stdout[-2000:]}")
    return r


def answers():
    if not os.path.exists(SOCKET):
        return False
    return docker("version", "--format", "{{.Server.Version}}", check_rc=False, timeout=20).returncode == 0


class Engine:
    """The dockerd of the test: start() finds or starts it, stop() ends only what it started."""

    def __init__(self, log_dir):
        self.log_path = os.path.join(log_dir, "dockerd.log")
        self.proc = None

    def start(self):
        for tool in (DOCKERD, DOCKER):
            check(os.access(tool, os.X_OK), f"{tool} missing: install docker.io (deploy/setup.sh PACKAGES)")
        if answers():
            print(f"ok   reusing the dockerd on {SOCKET} (pid {open(PIDFILE).read().strip()})")
            return
        if os.path.exists(PIDFILE):  # a stale pidfile from a killed run: dockerd refuses to start
            pid = int(open(PIDFILE).read().strip() or 0)
            check(not (pid and os.path.exists(f"/proc/{pid}") and
                       "dockerd" in open(f"/proc/{pid}/cmdline", "rb").read().decode(errors="replace")),
                  f"dockerd {pid} ({PIDFILE}) runs but does not answer on {SOCKET}")
            os.unlink(PIDFILE)
        os.makedirs(os.path.join(ROOT, "data"), exist_ok=True)
        os.makedirs(RUN, exist_ok=True)
        log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(
            [DOCKERD, "--bridge=none", "--iptables=false", "--ip-masq=false",
             "--data-root", os.path.join(ROOT, "data"), "--exec-root", RUN,
             "--host", "unix://" + SOCKET, "--pidfile", PIDFILE],
            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.time() + 60
        while not answers():
            if self.proc.poll() is not None:
                raise Failure(f"dockerd exited {self.proc.returncode}: {self.tail()}")
            check(time.time() < deadline, f"dockerd did not answer on {SOCKET} within 60 s: {self.tail()}")
            time.sleep(0.5)
        print(f"ok   started dockerd {self.proc.pid} (bridge none, data root {ROOT}/data)")

    def tail(self, n=20):
        try:
            return "\n".join(open(self.log_path, errors="replace").read().splitlines()[-n:])
        except OSError:
            return ""

    def stop(self):
        if self.proc is None or self.proc.poll() is not None:
            return
        os.kill(self.proc.pid, signal.SIGTERM)
        try:
            self.proc.wait(60)
        except subprocess.TimeoutExpired:
            os.kill(self.proc.pid, signal.SIGKILL)
            self.proc.wait()


def ensure_base(work_dir):
    """debian:bookworm in the engine: kept if present, else debootstrap + docker import."""
    if docker("image", "inspect", BASE, check_rc=False).returncode == 0:
        print(f"ok   base image {BASE} present")
        return
    for tool in ("/usr/sbin/debootstrap", "/usr/bin/tar"):
        check(os.access(tool, os.X_OK), f"{tool} missing: install debootstrap (deploy/setup.sh PACKAGES)")
    rootfs = os.path.join(work_dir, "rootfs")
    t0 = time.time()
    r = subprocess.run(["/usr/sbin/debootstrap", "--variant=minbase", "bookworm", rootfs, MIRROR],
                       capture_output=True, text=True, timeout=1800)
    check(r.returncode == 0, f"debootstrap bookworm from {MIRROR} exited {r.returncode}: {r.stdout[-2000:]}{r.stderr}")
    # As Debian's -slim images: no docs (copyright files stay), man pages, translations,
    # apt lists or package caches; dpkg skips them in later installs too.
    for sub in ("usr/share/man", "usr/share/info", "usr/share/locale", "usr/share/lintian",
                "var/lib/apt/lists", "var/cache/apt", "var/log"):
        d = os.path.join(rootfs, sub)
        for name in os.listdir(d) if os.path.isdir(d) else ():
            p = os.path.join(d, name)
            shutil.rmtree(p) if os.path.isdir(p) and not os.path.islink(p) else os.unlink(p)
    doc = os.path.join(rootfs, "usr/share/doc")
    for pkg in os.listdir(doc):
        for name in os.listdir(os.path.join(doc, pkg)) if os.path.isdir(os.path.join(doc, pkg)) else ():
            if name != "copyright":
                p = os.path.join(doc, pkg, name)
                shutil.rmtree(p) if os.path.isdir(p) and not os.path.islink(p) else os.unlink(p)
    with open(os.path.join(rootfs, "etc/dpkg/dpkg.cfg.d/slim"), "w") as f:
        f.write("path-exclude /usr/share/doc/*\npath-include /usr/share/doc/*/copyright\n"
                "path-exclude /usr/share/man/*\npath-exclude /usr/share/info/*\n"
                "path-exclude /usr/share/locale/*\npath-exclude /usr/share/lintian/*\n")
    tar = subprocess.Popen(["/usr/bin/tar", "-C", rootfs, "-c", "."], stdout=subprocess.PIPE)
    imp = subprocess.run([DOCKER, "import", "--change", 'CMD ["bash"]', "-", BASE], stdin=tar.stdout,
                         capture_output=True, text=True, env=env(), timeout=600)
    tar.stdout.close()
    check(tar.wait() == 0 and imp.returncode == 0, f"docker import of the debootstrap rootfs: {imp.stderr}")
    shutil.rmtree(rootfs, ignore_errors=True)
    print(f"ok   base image {BASE} made with debootstrap from {MIRROR} ({time.time() - t0:.0f} s)")


def build_image(src, tag, log_path, jobs=2):
    """docker build of deploy/docker/Dockerfile (BuildKit, host network for apt); seconds."""
    t0 = time.time()
    with open(log_path, "w") as log:
        r = subprocess.run([DOCKER, "build", "--network", "host", "--progress", "plain",
                            "--build-arg", f"JOBS={jobs}", "-f", os.path.join(src, "deploy/docker/Dockerfile"),
                            "-t", tag, src], stdout=log, stderr=subprocess.STDOUT, env=env(), timeout=3600)
    if r.returncode != 0:
        tail = "\n".join(open(log_path, errors="replace").read().splitlines()[-40:])
        raise Failure(f"docker build exited {r.returncode}:\n{tail}")
    return time.time() - t0

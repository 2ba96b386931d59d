"""Real-process test harness for the Perch service.

Starts perch-coordinator / perch-worker processes on a DDS domain of the test's own
(loopback config, or a network namespace's), runs `perch` client commands, kills
processes with real signals, reads the coordinator's metrics and database. Every process
is stopped by PID when the test ends. Python 3 standard library only.
"""

import ctypes
import json
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
import urllib.request


class Failure(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Failure(what)


def _die_with_parent():
    # PR_SET_PDEATHSIG: if the test process dies (a timeout kills it), its processes die too.
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)


class Proc:
    def __init__(self, name, args, log_path, env, netns=None):
        self.name = name
        self.log_path = log_path
        self.log = open(log_path, "ab")
        cmd = list(args)
        if netns:
            cmd = ["ip", "netns", "exec", netns] + cmd
        self.popen = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, env=env,
                                      start_new_session=True, preexec_fn=_die_with_parent)
        self.pid = self.popen.pid

    def alive(self):
        return self.popen.poll() is None

    def kill(self, sig=signal.SIGKILL):
        if self.alive():
            os.kill(self.pid, sig)

    def stop(self, timeout=10):
        if self.alive():
            os.kill(self.pid, signal.SIGTERM)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                os.kill(self.pid, signal.SIGKILL)
                self.popen.wait()
        self.log.close()

    def tail(self, n=30):
        try:
            with open(self.log_path, "rb") as f:
                lines = f.read().decode(errors="replace").splitlines()
            return "\n".join(lines[-n:])
        except OSError:
            return ""


def domain_offset():
    """The shift of $PERCH_TEST_DOMAIN_OFFSET (see Cluster)."""
    return int(os.environ.get("PERCH_TEST_DOMAIN_OFFSET", "0"))


class Cluster:
    """Processes of one test. `domain` must be unique among tests that may run at once.
    $PERCH_TEST_DOMAIN_OFFSET (default 0) shifts every test's domain and metrics port, so
    two checkouts can run their suites on one machine at once (domains stay below 232)."""

    def __init__(self, name, domain, metrics_port=None):
        self.name = name
        self.bin = os.environ["PERCH_BIN"]
        self.src = os.environ["PERCH_SRC"]
        offset = domain_offset()
        domain += offset
        if metrics_port:
            metrics_port += offset
        self.domain = domain
        self.metrics_port = metrics_port or (19000 + domain)
        self.tmp = tempfile.mkdtemp(prefix=f"perch-{name}-")
        self.procs = []
        self.env = dict(os.environ)
        self.env["PERCH_DDS_DOMAIN"] = str(domain)
        self.env.pop("CYCLONEDDS_URI", None)
        self.coordinator = None

    # --- processes ---------------------------------------------------------------------
    def start(self, name, args, netns=None, config=None):
        env = dict(self.env)
        if config:
            env["PERCH_DDS_CONFIG"] = config
        p = Proc(name, args, os.path.join(self.tmp, name + ".log"), env, netns)
        self.procs.append(p)
        return p

    def start_coordinator(self, db=None, args=(), netns=None, config=None, name="coordinator"):
        db = db or os.path.join(self.tmp, "perch.sqlite")
        self.db = db
        self.coordinator = self.start(
            name, [f"{self.bin}/perch-coordinator", "--db", db, "--metrics-port",
                   str(self.metrics_port)] + list(args), netns, config)
        self.wait_metrics(netns)
        return self.coordinator

    def start_worker(self, name, threads=1, args=(), netns=None, config=None):
        return self.start(name, [f"{self.bin}/perch-worker", "--threads", str(threads),
                                 "--name", name] + list(args), netns, config)

    def perch(self, *args, netns=None, config=None, check_rc=True, timeout=300):
        env = dict(self.env)
        if config:
            env["PERCH_DDS_CONFIG"] = config
        cmd = [f"{self.bin}/perch"] + list(args)
        if netns:
            cmd = ["ip", "netns", "exec", netns] + cmd
        r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
        if check_rc and r.returncode != 0:
            raise Failure(f"perch {' '.join(args)} exited {r.returncode}: {r.stderr}{r.stdout}")
        return r

    def stop_all(self):
        for p in reversed(self.procs):
            p.stop()

    def dump_logs(self):
        for p in self.procs:
            print(f"--- {p.name} (pid {p.pid}) ---\n{p.tail()}", file=sys.stderr)

    # --- observation ---------------------------------------------------------------------
    def metrics(self, netns=None):
        url = f"http://127.0.0.1:{self.metrics_port}/metrics"
        if netns:
            text = subprocess.run(["ip", "netns", "exec", netns, "python3", "-c",
                                   f"import urllib.request;print(urllib.request.urlopen('{url}',timeout=2).read().decode())"],
                                  capture_output=True, text=True, timeout=10).stdout
        else:
            text = urllib.request.urlopen(url, timeout=2).read().decode()
        out = {}
        for line in text.splitlines():
            if line.startswith("#") or not line.strip():
                continue
            key, value = line.rsplit(" ", 1)
            out[key] = float(value)
        return out

    def wait_metrics(self, netns=None, timeout=20):
        end = time.time() + timeout
        while time.time() < end:
            try:
                return self.metrics(netns)
            except Exception:
                if self.coordinator and not self.coordinator.alive():
                    raise Failure("coordinator exited:\n" + self.coordinator.tail())
                time.sleep(0.1)
        raise Failure("coordinator metrics never came up")

    def wait_until(self, what, predicate, timeout=60, interval=0.1):
        end = time.time() + timeout
        while time.time() < end:
            v = predicate()
            if v:
                return v
            time.sleep(interval)
        raise Failure(f"timed out waiting for {what}")

    def wait_workers(self, n, netns=None, timeout=30):
        self.wait_until(f"{n} workers", lambda: self.metrics(netns).get("perch_workers_alive", 0) >= n,
                        timeout)

    def submit(self, sweep, *extra, netns=None, config=None):
        r = self.perch("submit", sweep, *extra, netns=netns, config=config)
        return r.stdout.strip()

    def status(self, sweep_id, netns=None, config=None):
        r = self.perch("status", sweep_id, netns=netns, config=config)
        m = re.search(r"(\w+)\s+([\d.]+)%", r.stdout)
        return m.group(1), float(m.group(2))

    def watch(self, sweep_id, netns=None, config=None, timeout=600):
        return self.perch("watch", sweep_id, netns=netns, config=config, check_rc=False,
                          timeout=timeout)

    def envelope(self, sweep_id, out, netns=None, config=None):
        self.perch("envelope", sweep_id, "--out", out, netns=netns, config=config)
        return out

    def run_embedded(self, sweep, out):
        self.perch("run", sweep, "--out", out, "--quiet")
        return out

    def db_query(self, sql, *params):
        con = sqlite3.connect(f"file:{self.db}?mode=ro", uri=True, timeout=10)
        try:
            return con.execute(sql, params).fetchall()
        finally:
            con.close()

    def write_sweep(self, name, text):
        path = os.path.join(self.tmp, name)
        with open(path, "w") as f:
            f.write(text.replace("$SRC", self.src))
        return path


class TwoHosts:
    """Two network namespaces joined by a veth pair, with addresses of the test's own
    (10.<subnet + pid % 100>.<third>.1 and .2): nothing reaches the real interface.
    `with TwoHosts(...) as h:` creates them (h.na, h.nb, h.va, h.vb, h.addr_a, h.addr_b)
    and deletes both namespaces (and so the veth) on the way out; stop the processes
    running in them first."""

    def __init__(self, names, veths, subnet, third):
        tag = str(os.getpid() % 10000)
        self.na, self.nb = (n + tag for n in names)
        self.va, self.vb = (v + tag for v in veths)
        sub = subnet + (os.getpid() % 100)
        self.addr_a, self.addr_b = f"10.{sub}.{third}.1", f"10.{sub}.{third}.2"

    @staticmethod
    def ip(*args):
        subprocess.run(["ip"] + list(args), check=True, capture_output=True)

    def __enter__(self):
        try:
            ip = self.ip
            ip("netns", "add", self.na)
            ip("netns", "add", self.nb)
            ip("link", "add", self.va, "type", "veth", "peer", "name", self.vb)
            ip("link", "set", self.va, "netns", self.na)
            ip("link", "set", self.vb, "netns", self.nb)
            ip("-n", self.na, "addr", "add", f"{self.addr_a}/24", "dev", self.va)
            ip("-n", self.nb, "addr", "add", f"{self.addr_b}/24", "dev", self.vb)
            for ns, dev in ((self.na, self.va), (self.nb, self.vb)):
                ip("-n", ns, "link", "set", "lo", "up")
                ip("-n", ns, "link", "set", dev, "up")
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc):
        for ns in (self.na, self.nb):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        return False


def identical(a, b):
    with open(a, "rb") as f, open(b, "rb") as g:
        return f.read() == g.read()


def cells_exact(envelope_json, samples):
    j = json.load(open(envelope_json))
    return all(c["n"] == samples for c in j["cells"]) and j["provenance"]["complete"]


def main(test, name, domain):
    """Runs test(cluster); prints logs and exits 1 on failure."""
    c = Cluster(name, domain)
    ok = False

    def on_signal(signum, frame):
        c.stop_all()
        sys.exit(1)

    signal.signal(signal.SIGTERM, on_signal)
    try:
        test(c)
        ok = True
    except Exception as e:  # noqa: BLE001 - report every failure with the logs
        print(f"FAIL {name}: {e}", file=sys.stderr)
        import traceback
        traceback.print_exc()
        c.dump_logs()
    finally:
        c.stop_all()
        if ok:
            shutil.rmtree(c.tmp, ignore_errors=True)
    print(f"{'PASS' if ok else 'FAIL'} {name}")
    sys.exit(0 if ok else 1)

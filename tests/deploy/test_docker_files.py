"""deploy/docker without a Docker engine: the Dockerfile's stages and paths, the runtime
package list against the libraries the built binaries really link, the image's layout
(entrypoint finding binaries and the config writer beside it), the health check against a
real HTTP server, and deploy/setup.sh as the build stage runs it."""

import http.server
import os
import re
import shutil
import subprocess
import tempfile
import threading

from deploylib import DEPLOY, SRC, run_checks
from harness import check

DOCKER = os.path.join(DEPLOY, "docker")
BIN = os.environ.get("PERCH_BIN", os.path.join(SRC, "build", "bin"))
BINARIES = ["perch", "perch-coordinator", "perch-worker"]


def dockerfile_stages():
    """[(stage name, base, [(instruction, args)])] with ARG defaults substituted."""
    args, stages = {}, []
    text = open(os.path.join(DOCKER, "Dockerfile")).read().replace("\\\n", " ")
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        inst, _, rest = line.partition(" ")
        inst = inst.upper()
        if inst == "ARG" and "=" in rest and not stages:
            k, v = rest.split("=", 1)
            args[k.strip()] = v.strip()
        elif inst == "FROM":
            m = re.fullmatch(r"(\S+)\s+AS\s+(\S+)", rest.strip(), re.I)
            check(m, f"Dockerfile: FROM {rest} has no stage name")
            base = re.sub(r"\$\{(\w+)\}", lambda g: args.get(g.group(1), "?"), m.group(1))
            stages.append((m.group(2), base, []))
        else:
            check(stages, f"Dockerfile: {inst} before FROM")
            stages[-1][2].append((inst, rest.strip()))
    return stages


def dockerfile_builds_then_slims():
    stages = dockerfile_stages()
    check([s[0] for s in stages] == ["build", "runtime"], f"stages {[s[0] for s in stages]}")
    for name, base, _ in stages:
        check(base == "debian:bookworm", f"stage {name} is based on {base}, not Debian 12")
    build, runtime = stages[0][2], stages[1][2]
    runs = " ".join(a for i, a in build if i == "RUN")
    check("deploy/setup.sh --build-only" in runs, "build stage does not run deploy/setup.sh --build-only")
    check(re.search(r"cmake --build .*--target perch perch-coordinator perch-worker", runs), "build stage targets")
    rt_runs = " ".join(a for i, a in runtime if i == "RUN")
    check("-dev" not in rt_runs and "setup.sh" not in rt_runs, "runtime stage installs build packages")
    copied = [a for i, a in runtime if i == "COPY"]
    from_build = [a for a in copied if a.startswith("--from=build")]
    check(from_build and all(f"/build/bin/{b}" in from_build[0] for b in BINARIES), f"binaries copied: {from_build}")
    targets = set()
    for a in copied:
        parts = a.split()
        if not parts[0].startswith("--from"):
            for src in parts[:-1]:
                check(os.path.exists(os.path.join(SRC, src)), f"Dockerfile: COPY {src}: no such file in the repository")
        targets.add(parts[-1])
    entry = [a for i, a in runtime if i == "ENTRYPOINT"]
    check(entry and re.search(r'"(/[^"]+)"', entry[0]).group(1) in targets, f"ENTRYPOINT {entry} is not copied in")
    user = [a for i, a in runtime if i == "USER"]
    check(user and user[-1] not in ("root", "0"), "runtime runs as root")
    ignore = [l.strip() for l in open(os.path.join(DOCKER, "Dockerfile.dockerignore")) if not l.startswith("#")]
    check("build-*" in ignore and "build" in ignore, "build trees are not kept out of the context")
    check(".git" not in ignore, ".git is needed in the context: the binaries name their commit")


def runtime_packages_cover_the_binaries():
    listed = {l.strip() for l in open(os.path.join(DOCKER, "runtime-packages.txt")) if l.strip() and not l.startswith("#")}
    needed = {}
    for b in BINARIES:
        path = os.path.join(BIN, b)
        check(os.access(path, os.X_OK), f"{path} missing: build perch, perch-coordinator and perch-worker first")
        ldd = subprocess.run(["ldd", path], capture_output=True, text=True, check=True).stdout
        where = dict(re.findall(r"^\s*(\S+) => (\S+)", ldd, re.M))
        # The dynamic loader (NEEDED explicitly by binaries linked with -fPIC libraries) is
        # listed by its path alone: "/lib64/ld-linux-x86-64.so.2 (0x...)".
        for path in re.findall(r"^\s*(/\S+) \(0x", ldd, re.M):
            where.setdefault(os.path.basename(path), path)
        elf = subprocess.run(["readelf", "-d", path], capture_output=True, text=True, check=True).stdout
        for lib in re.findall(r"\(NEEDED\).*\[(.+)\]", elf):
            check(lib in where, f"{b}: {lib} not found by ldd")
            real = os.path.realpath(where[lib])
            owner = subprocess.run(["dpkg", "-S", real], capture_output=True, text=True)
            if owner.returncode != 0:  # merged /usr: dpkg knows the /lib path
                owner = subprocess.run(["dpkg", "-S", real.replace("/usr/lib/", "/lib/", 1)], capture_output=True, text=True)
            check(owner.returncode == 0, f"{b}: no Debian package owns {real}")
            needed.setdefault(owner.stdout.split(":")[0], set()).add(f"{b}:{lib}")
    missing = {p: sorted(v) for p, v in needed.items() if p not in listed}
    check(not missing, f"deploy/docker/runtime-packages.txt lacks {missing}")
    r = subprocess.run(["apt-cache", "show", "--no-all-versions"] + sorted(listed), capture_output=True, text=True)
    known = set(re.findall(r"^Package: (\S+)", r.stdout, re.M))
    check(listed <= known, f"runtime-packages.txt: not Debian packages here: {sorted(listed - known)}")


def image_layout_works():
    """The image's /usr/local/bin: binaries, perch-entrypoint, perch-cyclone-config."""
    root = tempfile.mkdtemp(prefix="perch-image-")
    try:
        for b in BINARIES:
            os.symlink(os.path.join(BIN, b), os.path.join(root, b))
        shutil.copy(os.path.join(DOCKER, "entrypoint.sh"), os.path.join(root, "perch-entrypoint"))
        shutil.copy(os.path.join(DOCKER, "cyclone-config.sh"), os.path.join(root, "perch-cyclone-config"))
        env = {"PATH": "/usr/bin:/bin", "PERCH_RUN_DIR": os.path.join(root, "run"), "PERCH_INTERFACE": "lo",
               "HOME": root}
        for args, needle in ((["coordinator", "--version"], "perch-coordinator"),
                             (["worker", "--version"], "perch-worker"), (["perch", "--version"], "perch")):
            r = subprocess.run([os.path.join(root, "perch-entrypoint")] + args, capture_output=True, text=True,
                               env=env, timeout=30)
            check(r.returncode == 0 and needle in r.stdout, f"entrypoint {args}: {r.returncode} {r.stderr}")
        xml = open(os.path.join(root, "run", "cyclonedds.xml")).read()
        check('name="lo"' in xml and "<AllowMulticast>false" in xml, "config written in the image layout")
        env["PERCH_INTERFACE"] = "auto"
        r = subprocess.run([os.path.join(root, "perch-cyclone-config"), os.path.join(root, "auto.xml")], env=env)
        check(r.returncode == 0 and 'autodetermine="true"' in open(os.path.join(root, "auto.xml")).read(),
              "PERCH_INTERFACE=auto does not give autodetermine")
    finally:
        shutil.rmtree(root, ignore_errors=True)


def healthcheck_reads_healthz():
    state = {"code": 200}

    class H(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(state["code"] if self.path == "/healthz" else 404)
            self.end_headers()

        def log_message(self, *a):
            pass

    srv = http.server.HTTPServer(("127.0.0.1", 19053), H)
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    hc = os.path.join(DOCKER, "healthcheck.sh")
    run = lambda **e: subprocess.run([hc], env={"PATH": "/usr/bin:/bin", **e}, capture_output=True, text=True).returncode
    try:
        check(run(PERCH_ROLE="coordinator", PERCH_METRICS_PORT="19053") == 0, "healthy coordinator reported unhealthy")
        state["code"] = 503
        check(run(PERCH_ROLE="coordinator", PERCH_METRICS_PORT="19053") == 1, "503 from /healthz reported healthy")
    finally:
        srv.shutdown()
        srv.server_close()
    check(run(PERCH_ROLE="coordinator", PERCH_METRICS_PORT="19053") == 1, "no listener reported healthy")
    check(run(PERCH_ROLE="worker") == 0, "a worker container reported unhealthy")


def setup_script_runs():
    r = subprocess.run([os.path.join(DEPLOY, "setup.sh"), "--no-apt"], capture_output=True, text=True, timeout=600)
    check(r.returncode == 0, f"deploy/setup.sh --no-apt exited {r.returncode}: {r.stderr}")
    text = open(os.path.join(DEPLOY, "setup.sh")).read()
    pkgs = set(re.search(r"^PACKAGES=\((.*?)\n\)", text, re.S | re.M).group(1).split())
    build = set(re.search(r"^BUILD_PACKAGES=\((.*?)\n\)", text, re.S | re.M).group(1).split())
    check('"${BUILD_PACKAGES[@]}"' in pkgs, "PACKAGES does not include BUILD_PACKAGES")
    check("docker.io" not in build and "chromium" not in build, "the image's build stage would install test tools")
    for p in ("python3-yaml", "systemd", "yamllint", "docker-compose", "docker.io", "debootstrap"):
        check(p in pkgs, f"deploy/setup.sh PACKAGES lacks {p} (the deploy tests use it)")


if __name__ == "__main__":
    run_checks("deploy-docker-files", [dockerfile_builds_then_slims, runtime_packages_cover_the_binaries,
                                       image_layout_works, healthcheck_reads_healthz, setup_script_runs])

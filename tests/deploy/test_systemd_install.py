"""deploy/install.sh into temporary roots (DESTDIR style) and the systemd units it installs:
every file in place with its mode, units pointing at the installed binaries,
`systemd-analyze verify` clean (no warning about our units; a unit with a misspelt key does
warn, so the check can fail), `systemd-analyze security` exposure at most 2.0 for both, the
admin's settings kept on reinstall, --prefix /usr putting settings in /etc, bad arguments
refused; the installed entrypoint finds the installed config writer."""

import os
import re
import shutil
import stat
import subprocess
import tempfile

from deploylib import DEPLOY, SRC, run_checks
from harness import check

BIN = os.environ.get("PERCH_BIN", os.path.join(SRC, "build", "bin"))
INSTALL = os.path.join(DEPLOY, "install.sh")
UNITS = ["perch-coordinator.service", "perch-worker@.service"]
ROOTS = []


def install(*args):
    root = tempfile.mkdtemp(prefix="perch-root-")
    ROOTS.append(root)
    r = subprocess.run([INSTALL, "--bin-dir", BIN, "--destdir", root] + list(args), capture_output=True, text=True)
    check(r.returncode == 0, f"install.sh {args}: {r.returncode} {r.stderr}")
    # systemd-analyze --root needs the distribution's units (sysinit.target, ...) in the root.
    os.makedirs(os.path.join(root, "usr/lib/systemd"), exist_ok=True)
    shutil.copytree("/usr/lib/systemd/system", os.path.join(root, "usr/lib/systemd/system"), symlinks=True)
    return root


def verify(root, *units):
    r = subprocess.run(["systemd-analyze", "verify", f"--root={root}"] + list(units), capture_output=True,
                       text=True, cwd=os.path.join(root, "etc/systemd/system"), timeout=60)
    ours = [l for l in (r.stdout + r.stderr).splitlines() if "perch" in l]
    return r.returncode, ours


def files_in_place():
    root = install()
    p = lambda rel: os.path.join(root, rel.lstrip("/"))
    for b in ["perch", "perch-coordinator", "perch-worker", "perch-entrypoint", "perch-cyclone-config"]:
        check(os.stat(p(f"/usr/local/bin/{b}")).st_mode & 0o777 == 0o755, f"{b} not installed 0755")
    for f in ["cyclonedds.xml", "coordinator.env", "worker-main.env"]:
        check(os.path.isfile(p(f"/usr/local/etc/perch/{f}")), f"/usr/local/etc/perch/{f} missing")
    for f in ["loopback.xml", "lan.xml", "unicast-peers.xml"]:
        check(os.path.isfile(p(f"/usr/local/share/perch/cyclonedds/{f}")), f"{f} missing")
    check(open(p("/usr/local/etc/perch/cyclonedds.xml")).read() ==
          open(os.path.join(DEPLOY, "cyclonedds/loopback.xml")).read(), "default config is not loopback")
    for u in UNITS:
        text = open(p(f"/etc/systemd/system/{u}")).read()
        exe = re.search(r"^ExecStart=(\S+)", text, re.M).group(1)
        check(os.access(p(exe), os.X_OK), f"{u}: ExecStart {exe} is not an installed binary")
        for path in re.findall(r"^EnvironmentFile=-?(\S+)", text, re.M):
            check(os.path.isdir(p(os.path.dirname(path))), f"{u}: EnvironmentFile dir {path} not installed")


def units_verify_clean():
    root = install()
    rc, ours = verify(root, "perch-coordinator.service", "perch-worker@main.service")
    check(rc == 0 and not ours, f"systemd-analyze verify: rc {rc}\n" + "\n".join(ours))
    unit = os.path.join(root, "etc/systemd/system/perch-coordinator.service")
    text = open(unit).read()
    open(unit, "w").write(text.replace("ProtectSystem=strict", "ProtectSystm=strict"))
    rc, ours = verify(root, "perch-coordinator.service")
    check(any("ProtectSystm" in l for l in ours), "a misspelt key went unnoticed: the verify check is blind")
    open(unit, "w").write(text.replace("/usr/local/bin/perch-coordinator", "/usr/local/bin/perch-nothing"))
    rc, ours = verify(root, "perch-coordinator.service")
    check(rc != 0, "a missing ExecStart binary went unnoticed")


def units_hardened():
    root = install()
    for u in ["perch-coordinator.service", "perch-worker@main.service"]:
        r = subprocess.run(["systemd-analyze", "security", "--offline=true", f"--root={root}", u],
                           capture_output=True, text=True, cwd=os.path.join(root, "etc/systemd/system"), timeout=60)
        m = re.search(r"Overall exposure level for \S+: ([\d.]+)", r.stdout)
        check(m, f"systemd-analyze security {u}: {r.stdout[-300:]}{r.stderr}")
        check(float(m.group(1)) <= 2.0, f"{u}: exposure {m.group(1)} > 2.0")
    coord = open(os.path.join(DEPLOY, "systemd/perch-coordinator.service")).read()
    check("StateDirectory=perch" in coord and "DynamicUser=yes" in coord, "coordinator: state directory / user")
    check("--db %S/perch/perch.sqlite" in coord, "coordinator database not in its StateDirectory")
    # The REST API and dashboard: on, on 127.0.0.1, the token beside the database.
    check(re.search(r"--api-port \$\{PERCH_API_PORT\}", coord) and
          re.search(r"^Environment=PERCH_API_PORT=[1-9]\d*$", coord, re.M), "coordinator: no --api-port")
    check(re.search(r"--api-address \$\{PERCH_API_ADDRESS\}", coord) and
          "Environment=PERCH_API_ADDRESS=127.0.0.1" in coord, "coordinator: the API is not on 127.0.0.1")
    check("--api-token-file %S/perch/perch.sqlite.api-token" in coord,
          "coordinator: the API token is not kept beside the database")


def reinstall_keeps_settings_and_prefix_usr():
    root = install()
    cfg = os.path.join(root, "usr/local/etc/perch/cyclonedds.xml")
    open(cfg, "w").write("<!-- the admin's -->")
    r = subprocess.run([INSTALL, "--bin-dir", BIN, "--destdir", root], capture_output=True, text=True)
    check(r.returncode == 0 and open(cfg).read() == "<!-- the admin's -->", "reinstall overwrote the settings")
    root = install("--prefix", "/usr")
    unit = open(os.path.join(root, "etc/systemd/system/perch-worker@.service")).read()
    check("ExecStart=/usr/bin/perch-worker" in unit and "/etc/perch/worker-%i.env" in unit, "prefix /usr unit paths")
    check(os.path.isfile(os.path.join(root, "etc/perch/cyclonedds.xml")), "prefix /usr: settings not in /etc/perch")
    check("/usr/local" not in unit, "prefix /usr unit still names /usr/local")
    rc, ours = verify(root, "perch-coordinator.service", "perch-worker@a.service")
    check(rc == 0 and not ours, "prefix /usr units do not verify: " + "\n".join(ours))


def bad_arguments_refused():
    for args, needle in ((["--prefix", "relative"], "absolute"), (["--bogus"], "unknown argument"),
                         (["--bin-dir", "/nonexistent"], "/nonexistent/perch is missing")):
        r = subprocess.run([INSTALL, "--destdir", tempfile.gettempdir() + "/perch-never"] + args,
                           capture_output=True, text=True)
        check(r.returncode == 2 and needle in r.stderr, f"install.sh {args}: {r.returncode} {r.stderr}")
    check(not os.path.exists(tempfile.gettempdir() + "/perch-never"), "a refused install wrote files")


def manual_and_completion_installed():
    # Where Debian's man-db, bash-completion and zsh look: /usr/local (and /usr for --prefix /usr).
    for prefix, zsh_dir in (("/usr/local", "usr/local/share/zsh/site-functions"),
                            ("/usr", "usr/share/zsh/vendor-completions")):
        root = install("--prefix", prefix)
        base = os.path.join(root, prefix.lstrip("/"))
        man = os.path.join(base, "share/man/man1")
        pages = sorted(os.listdir(man)) if os.path.isdir(man) else []
        check("perch.1.gz" in pages and "perch-run.1.gz" in pages and "perch-params.1.gz" in pages,
              f"{prefix}: man pages missing: {pages}")
        r = subprocess.run(["man", "-l", "-P", "cat", os.path.join(man, "perch-run.1.gz")],
                           capture_output=True, text=True, env={**os.environ, "MANWIDTH": "120"})
        check(r.returncode == 0 and "--resume" in r.stdout, f"{prefix}: perch-run.1.gz does not render: {r.stderr}")
        bash = os.path.join(base, "share/bash-completion/completions/perch")
        check(os.path.isfile(bash) and "complete -o filenames -F _perch perch" in open(bash).read(),
              f"{prefix}: bash completion missing")
        zsh = os.path.join(root, zsh_dir, "_perch")
        check(os.path.isfile(zsh) and open(zsh).readline().strip() == "#compdef perch",
              f"{prefix}: zsh completion missing from {zsh_dir}")
        for f in [bash, zsh, os.path.join(man, "perch.1.gz")]:
            check(os.stat(f).st_mode & 0o777 == 0o644, f"{f} not 0644")


def python_package_installed():
    """`import perch` with Debian's /usr/bin/python3 from the installed site directory
    (staged here: the root's copy of it on PYTHONPATH), the same version as the build."""
    ver = subprocess.run(["/usr/bin/python3", "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
                         capture_output=True, text=True, check=True).stdout.strip()
    for prefix, site in (("/usr/local", f"usr/local/lib/python{ver}/dist-packages"),
                         ("/usr", "usr/lib/python3/dist-packages")):
        root = install("--prefix", prefix)
        pkg = os.path.join(root, site, "perch")
        check(os.path.isfile(os.path.join(pkg, "__init__.py")), f"{prefix}: no perch package in {site}")
        for f in os.listdir(pkg):
            check(os.stat(os.path.join(pkg, f)).st_mode & 0o777 == 0o644, f"{prefix}: {f} not 0644")
        r = subprocess.run(["/usr/bin/python3", "-c", "import perch; print(perch.__file__, "
                            "perch.simulate(vn=1.4, vt=0.3).outcome)"], capture_output=True, text=True,
                           env={"PATH": "/usr/bin:/bin", "PYTHONPATH": os.path.join(root, site)},
                           cwd=root, timeout=60)
        check(r.returncode == 0 and r.stdout.split() == [os.path.join(pkg, "__init__.py"), "success"],
              f"{prefix}: installed perch: {r.stdout} {r.stderr}")
    # The site directory of /usr/local is on Debian's python3 path (no PYTHONPATH needed).
    r = subprocess.run(["/usr/bin/python3", "-c", "import sys; print('\\n'.join(sys.path))"],
                       capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"})
    check(f"/usr/local/lib/python{ver}/dist-packages" in r.stdout.split("\n"), f"sys.path: {r.stdout}")


def installed_entrypoint_runs():
    root = install()
    bindir = os.path.join(root, "usr/local/bin")
    env = {"PATH": "/usr/bin:/bin", "PERCH_INTERFACE": "lo", "PERCH_RUN_DIR": os.path.join(root, "run")}
    r = subprocess.run([os.path.join(bindir, "perch-entrypoint"), "worker", "--version"], capture_output=True,
                       text=True, env=env, timeout=30)
    check(r.returncode == 0 and "perch-worker" in r.stdout, f"installed entrypoint: {r.stderr}")


if __name__ == "__main__":
    try:
        run_checks("deploy-systemd-install", [files_in_place, units_verify_clean, units_hardened,
                                              reinstall_keeps_settings_and_prefix_usr, bad_arguments_refused,
                                              manual_and_completion_installed, python_package_installed,
                                              installed_entrypoint_runs])
    finally:
        for r in ROOTS:
            shutil.rmtree(r, ignore_errors=True)

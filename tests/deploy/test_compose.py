"""deploy/compose/compose.yaml: the structure fits the entrypoint and the Dockerfile (one
coordinator with the database on a named volume, workers that scale and name the
coordinator's service as their peer, one domain), broken copies are rejected,
`docker-compose config` (Debian's v1, no daemon needed) accepts it and scales the workers
with PERCH_WORKERS, and yamllint passes."""

import copy
import os
import re
import shutil
import subprocess

import yaml

from deploylib import DEPLOY, SRC, expect_failure, run_checks
from harness import check

COMPOSE = os.path.join(DEPLOY, "compose", "compose.yaml")
ENTRY = open(os.path.join(DEPLOY, "docker", "entrypoint.sh")).read()
DOC = yaml.safe_load(open(COMPOSE))


def check_compose(doc):
    s = doc["services"]
    check({"coordinator", "worker"} <= set(s), f"services: {sorted(s)}")
    coord, worker = s["coordinator"], s["worker"]
    ce, we = coord["environment"], worker["environment"]
    check(ce.get("PERCH_ROLE") == "coordinator" and we.get("PERCH_ROLE") == "worker", "roles")
    db_dir = os.path.dirname(ce["PERCH_DB"])
    vols = [v.split(":") for v in coord.get("volumes", [])]
    named = [v[0] for v in vols if len(v) >= 2 and v[1] == db_dir]
    check(named and named[0] in (doc.get("volumes") or {}), f"PERCH_DB's dir {db_dir} is not on a named volume")
    check(not worker.get("volumes"), "workers keep no state")
    check(we.get("PERCH_PEERS") == "coordinator", "workers must name the coordinator service as their peer")
    check(we.get("PERCH_DDS_DOMAIN") == ce.get("PERCH_DDS_DOMAIN"), "coordinator and workers on different domains")
    check("replicas" in worker.get("deploy", {}), "workers: no deploy.replicas")
    port = ce.get("PERCH_METRICS_PORT")
    check(any(p.endswith(f":{port}") for p in coord.get("ports", [])), f"metrics port {port} not published")
    # The REST API and dashboard: on, published on the host's loopback only.
    api = ce.get("PERCH_API_PORT")
    check(api and int(api) > 0, "coordinator: PERCH_API_PORT not set (the API and dashboard are off)")
    published = [p for p in coord.get("ports", []) if p.endswith(f":{api}")]
    check(published and all(p.startswith("127.0.0.1:") for p in published),
          f"API port {api}: published {published}, must be on 127.0.0.1 only")
    for svc in s.values():
        b = svc.get("build", {})
        ctx = os.path.normpath(os.path.join(os.path.dirname(COMPOSE), b.get("context", ".")))
        check(ctx == SRC and os.path.isfile(os.path.join(ctx, b.get("dockerfile", ""))), f"build {b}")
        for name in svc.get("environment", {}):
            check(re.search(rf"\b{name}\b", ENTRY), f"{name} is not read by the entrypoint")


def structure_fits():
    check_compose(DOC)


def broken_copies_are_rejected():
    def m(fn):
        d = copy.deepcopy(DOC)
        fn(d["services"])
        return d
    expect_failure("peer", check_compose, m(lambda s: s["worker"]["environment"].update(PERCH_PEERS="127.0.0.1")))
    expect_failure("no volume", check_compose, m(lambda s: s["coordinator"].pop("volumes")))
    expect_failure("env typo", check_compose, m(lambda s: s["worker"]["environment"].update(PERCH_THREAD="2")))
    expect_failure("API off", check_compose, m(lambda s: s["coordinator"]["environment"].pop("PERCH_API_PORT")))
    expect_failure("API on every interface", check_compose,
                   m(lambda s: s["coordinator"].update(ports=[p.replace("127.0.0.1:", "") for p in s["coordinator"]["ports"]])))


def docker_compose_config():
    exe = shutil.which("docker-compose")
    if not exe:
        print("     (docker-compose not installed)")
        return
    for n in ("2", "5"):
        env = dict(os.environ, PERCH_WORKERS=n)
        env.pop("DOCKER_HOST", None)
        r = subprocess.run([exe, "-f", COMPOSE, "config"], capture_output=True, text=True, env=env, timeout=60)
        check(r.returncode == 0, f"docker-compose config: {r.stderr}")
        out = yaml.safe_load(r.stdout)
        check(out["services"]["worker"]["deploy"]["replicas"] == int(n), f"PERCH_WORKERS={n}: {out['services']['worker']}")


def yamllint_clean():
    if not shutil.which("yamllint"):
        print("     (yamllint not installed)")
        return
    conf = "{extends: default, rules: {line-length: {max: 110}, document-start: disable, truthy: {check-keys: false}}}"
    r = subprocess.run(["yamllint", "-s", "-d", conf, COMPOSE], capture_output=True, text=True)
    check(r.returncode == 0, f"yamllint:\n{r.stdout}{r.stderr}")


if __name__ == "__main__":
    run_checks("deploy-compose", [structure_fits, broken_copies_are_rejected, docker_compose_config, yamllint_clean])

"""The Kubernetes ConfigMaps' Cyclone configs, verbatim, on two 'pods': network namespaces
joined by a veth pair (addresses of the test's own, nothing on the real interface). In the
worker namespace the name perch-coordinator resolves to the coordinator's address
(/etc/netns/NS/hosts, as cluster DNS would for the headless Service). The coordinator lists
no workers; workers list only the Service name; discovery is unicast (autodetermine picks
the veth, the only interface besides lo). Workers start through the entrypoint as the
Deployment runs them, before the coordinator exists; a client beside the coordinator (as
`kubectl exec`) submits a sweep; it completes with the envelope of `perch run`."""

import os
import shutil

from deploylib import DEPLOY, harness
from harness import check, identical
import k8slib

ENTRY = os.path.join(DEPLOY, "docker", "entrypoint.sh")
SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: k8s
samples_per_cell: 4
normal_velocity: {min: 0.4, max: 3.0, count: 14}
tangential_velocity: {min: 0.0, max: 0.8, count: 5}
"""


def test(c):
    docs = k8slib.load()
    objs = docs["objects"]
    svc = k8slib.one(objs, "Service")["metadata"]["name"]
    dep = k8slib.one(objs, "Deployment")["spec"]["template"]["spec"]["containers"][0]
    wenv = k8slib.env_of(dep)
    cfg_c = c.write_sweep("coordinator.xml", k8slib.one(objs, "ConfigMap", "perch-cyclonedds-coordinator")["data"]["cyclonedds.xml"])
    cfg_w = c.write_sweep("worker.xml", k8slib.one(objs, "ConfigMap", "perch-cyclonedds-worker")["data"]["cyclonedds.xml"])

    hosts = harness.TwoHosts(("perch-k8c", "perch-k8w"), ("pkc", "pkw"), 150, 8)
    na, nb, addr_a = hosts.na, hosts.nb, hosts.addr_a
    etc_b = f"/etc/netns/{nb}"
    with hosts:
        try:
            os.makedirs(etc_b, exist_ok=True)
            with open(f"{etc_b}/hosts", "w") as f:  # `ip netns exec` mounts it over /etc/hosts
                f.write(f"127.0.0.1 localhost\n{addr_a} {svc}\n")

            # Workers first, as a Deployment may start them: the entrypoint waits for the name.
            env = dict(c.env)
            env.update({k: v for k, v in wenv.items() if v is not None})
            env.update({"PERCH_DDS_CONFIG": cfg_w, "PERCH_DDS_DOMAIN": str(c.domain), "PERCH_BIN_DIR": c.bin,
                        "PERCH_THREADS": "1", "PERCH_RUN_DIR": os.path.join(c.tmp, "w-run")})
            for i in (1, 2):
                env["PERCH_WORKER_NAME"] = f"pod-w{i}"
                p = harness.Proc(f"w{i}", [ENTRY], os.path.join(c.tmp, f"w{i}.log"), env, netns=nb)
                c.procs.append(p)
            c.start_coordinator(netns=na, config=cfg_c)
            c.wait_workers(2, netns=na, timeout=60)
            r = c.perch("workers", netns=na, config=cfg_c)
            check("pod-w1" in r.stdout and "pod-w2" in r.stdout, r.stdout)
            print(f"ok   workers naming only '{svc}' found a coordinator that lists no workers")

            sweep = c.write_sweep("sweep.yaml", SWEEP)
            sid = c.submit(sweep, netns=na, config=cfg_c)
            w = c.watch(sid, netns=na, config=cfg_c)
            check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
            dist = c.envelope(sid, os.path.join(c.tmp, "dist"), netns=na, config=cfg_c)
            emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
            check(identical(f"{dist}/envelope.csv", f"{emb}/envelope.csv"), "envelope differs from perch run")
            workers = {row[0] for row in c.db_query("SELECT DISTINCT worker_id FROM results WHERE sweep_id = ?", sid)}
            check(len(workers) == 2, f"results came from {len(workers)} workers, not both pods")
            print("ok   sweep across the two 'pods' with the ConfigMap configs: envelope identical to perch run")
        finally:
            c.stop_all()
            shutil.rmtree(etc_b, ignore_errors=True)
            try:
                os.rmdir("/etc/netns")  # only if this test created it and nothing else is there
            except OSError:
                pass


if __name__ == "__main__":
    harness.main(test, "deploy-k8s-netns", 52)

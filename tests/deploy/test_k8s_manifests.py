"""deploy/k8s: every manifest parses and fits the others (k8slib.check_all); deliberately
broken copies are rejected (so the checks can fail); `kubectl kustomize` renders the same
objects when kubectl is installed (Debian 12's kubernetes-client is 1.20: too old for
kustomize v5 files, so the Python checks are the ones that always run); yamllint passes."""

import copy
import os
import shutil
import subprocess

import yaml

from deploylib import DEPLOY, expect_failure, run_checks
from harness import check
import k8slib

ENTRY = open(os.path.join(DEPLOY, "docker", "entrypoint.sh")).read()
DOCS = k8slib.load()


def manifests_fit_together():
    k8slib.check_all(DOCS, ENTRY)


def broken_copies_are_rejected():
    def mutated(fn):
        d = copy.deepcopy(DOCS)
        fn(d["objects"])
        return d

    def cm(objs, name):
        return k8slib.one(objs, "ConfigMap", name)["data"]

    def multicast(objs):
        d = cm(objs, "perch-cyclonedds-worker")
        d["cyclonedds.xml"] = d["cyclonedds.xml"].replace("<AllowMulticast>false", "<AllowMulticast>true")

    def wrong_peer(objs):
        d = cm(objs, "perch-cyclonedds-worker")
        d["cyclonedds.xml"] = d["cyclonedds.xml"].replace('"perch-coordinator"', '"coordinator"')

    def bad_xml(objs):
        d = cm(objs, "perch-cyclonedds-coordinator")
        d["cyclonedds.xml"] = d["cyclonedds.xml"].replace("</Peers>", "")

    def selector(objs):
        k8slib.one(objs, "Service")["spec"]["selector"] = {"app.kubernetes.io/name": "perch-worker"}

    def port(objs):
        c = k8slib.one(objs, "StatefulSet")["spec"]["template"]["spec"]["containers"][0]
        c["ports"][0]["containerPort"] = 9465

    def no_pvc(objs):
        del k8slib.one(objs, "StatefulSet")["spec"]["volumeClaimTemplates"]

    def typo_env(objs):
        c = k8slib.one(objs, "Deployment")["spec"]["template"]["spec"]["containers"][0]
        c["env"].append({"name": "PERCH_WAIT_FOR_PEER", "value": "1"})

    def api_open(objs):
        c = k8slib.one(objs, "StatefulSet")["spec"]["template"]["spec"]["containers"][0]
        for e in c["env"]:
            if e["name"] == "PERCH_API_ADDRESS":
                e["value"] = "0.0.0.0"

    def api_off(objs):
        c = k8slib.one(objs, "StatefulSet")["spec"]["template"]["spec"]["containers"][0]
        c["env"] = [e for e in c["env"] if e["name"] != "PERCH_API_PORT"]

    for fn in (multicast, wrong_peer, bad_xml, selector, port, no_pvc, typo_env, api_open, api_off):
        expect_failure(fn.__name__, k8slib.check_all, mutated(fn), ENTRY)


def kustomize_renders_the_same_objects():
    if not shutil.which("kubectl"):
        print("     (kubectl not installed: kustomize rendering not checked)")
        return
    r = subprocess.run(["kubectl", "kustomize", k8slib.K8S], capture_output=True, text=True, timeout=60)
    check(r.returncode == 0, f"kubectl kustomize failed: {r.stderr}")
    rendered = [d for d in yaml.safe_load_all(r.stdout) if d]
    key = lambda o: (o["kind"], o["metadata"]["name"])
    check(sorted(map(key, rendered)) == sorted(map(key, DOCS["objects"])), "rendered objects differ")
    for o in rendered:
        check(o["metadata"]["labels"].get("app.kubernetes.io/part-of") == "perch", f"{key(o)}: no part-of label")
    k8slib.check_all({"kustomization": DOCS["kustomization"], "objects": rendered}, ENTRY)


def yamllint_clean():
    if not shutil.which("yamllint"):
        print("     (yamllint not installed)")
        return
    conf = "{extends: default, rules: {line-length: {max: 110}, document-start: disable, truthy: {check-keys: false}}}"
    r = subprocess.run(["yamllint", "-s", "-d", conf, k8slib.K8S], capture_output=True, text=True)
    check(r.returncode == 0, f"yamllint:\n{r.stdout}{r.stderr}")


if __name__ == "__main__":
    run_checks("deploy-k8s-manifests", [manifests_fit_together, broken_copies_are_rejected,
                                        kustomize_renders_the_same_objects, yamllint_clean])

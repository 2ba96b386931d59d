"""Reads deploy/k8s (the kustomization and its resources) and checks that the pieces fit:
selectors, the headless Service, the PVC, ConfigMaps and their Cyclone XML, peers, ports,
probes, and the entrypoint's variables. Used by test_k8s_manifests.py and test_k8s_netns.py."""

import os
import re
import xml.etree.ElementTree as ET

import yaml

from deploylib import DEPLOY
from harness import Failure, check

K8S = os.path.join(DEPLOY, "k8s")
NS = "{https://cdds.io/config}"


def load(k8s_dir=K8S):
    """{"kustomization": dict, "objects": [dict]} with every object of every resource file."""
    kpath = os.path.join(k8s_dir, "kustomization.yaml")
    kust = yaml.safe_load(open(kpath))
    objs = []
    for res in kust.get("resources", []):
        path = os.path.join(k8s_dir, res)
        check(os.path.isfile(path), f"{kpath}: resource {res} does not exist")
        for doc in yaml.safe_load_all(open(path)):
            if doc:
                doc["_file"] = res
                objs.append(doc)
    return {"kustomization": kust, "objects": objs}


def one(objs, kind, name=None):
    found = [o for o in objs if o["kind"] == kind and (name is None or o["metadata"]["name"] == name)]
    check(len(found) == 1, f"expected one {kind} {name or ''}, found {len(found)}")
    return found[0]


def env_of(container):
    return {e["name"]: e.get("value") for e in container.get("env", [])}


def selects(selector, labels):
    return all(labels.get(k) == v for k, v in selector.items())


def cyclone_xml(objs, configmap_name):
    cm = one(objs, "ConfigMap", configmap_name)
    check("cyclonedds.xml" in cm.get("data", {}), f"ConfigMap {configmap_name}: no cyclonedds.xml key")
    try:
        return ET.fromstring(cm["data"]["cyclonedds.xml"].encode())
    except ET.ParseError as e:
        raise Failure(f"ConfigMap {configmap_name}: cyclonedds.xml is not well-formed XML: {e}")


def peers_of(root):
    return [p.get("address") for p in root.iter(f"{NS}Peer")]


def check_cyclone(root, what):
    check(root.tag == f"{NS}CycloneDDS", f"{what}: root element {root.tag}")
    check([e.text for e in root.iter(f"{NS}AllowMulticast")] == ["false"], f"{what}: AllowMulticast must be false")
    check([e.text for e in root.iter(f"{NS}ParticipantIndex")] == ["auto"], f"{what}: ParticipantIndex must be auto")
    check(len(peers_of(root)) >= 1, f"{what}: no Peers (without multicast nothing is discovered)")


def pod_configmap(pod_spec, container, config_path):
    """The ConfigMap name mounted at config_path in this container."""
    mounts = {m["mountPath"]: m["name"] for m in container.get("volumeMounts", [])}
    check(config_path in mounts, f"{container['name']}: nothing mounted at PERCH_DDS_CONFIG={config_path}")
    vols = {v["name"]: v for v in pod_spec.get("volumes", [])}
    vol = vols.get(mounts[config_path])
    check(vol is not None and "configMap" in vol, f"{container['name']}: {config_path} is not a ConfigMap volume")
    return vol["configMap"]["name"]


def check_all(docs, entrypoint_text):
    objs = docs["objects"]
    kinds = sorted(o["kind"] for o in objs)
    check(kinds == ["ConfigMap", "ConfigMap", "Deployment", "Service", "StatefulSet"], f"kinds: {kinds}")
    sts = one(objs, "StatefulSet")
    svc = one(objs, "Service")
    dep = one(objs, "Deployment")

    # Coordinator: one replica, headless Service that selects exactly its pods, PVC for the db.
    check(sts["spec"]["replicas"] == 1, "StatefulSet: exactly one coordinator")
    check(svc["spec"].get("clusterIP") == "None", "Service must be headless (clusterIP: None)")
    check(sts["spec"]["serviceName"] == svc["metadata"]["name"], "StatefulSet serviceName is not the Service")
    sts_labels = sts["spec"]["template"]["metadata"]["labels"]
    dep_labels = dep["spec"]["template"]["metadata"]["labels"]
    check(selects(sts["spec"]["selector"]["matchLabels"], sts_labels), "StatefulSet selector misses its pods")
    check(selects(dep["spec"]["selector"]["matchLabels"], dep_labels), "Deployment selector misses its pods")
    check(selects(svc["spec"]["selector"], sts_labels), "Service selector misses the coordinator pods")
    check(not selects(svc["spec"]["selector"], dep_labels), "Service selector also selects workers")
    check(not selects(dep["spec"]["selector"]["matchLabels"], sts_labels), "worker selector selects the coordinator")

    cpod = sts["spec"]["template"]["spec"]
    (coord,) = cpod["containers"]
    cenv = env_of(coord)
    check(cenv.get("PERCH_ROLE") == "coordinator", "coordinator: PERCH_ROLE")
    claims = [t["metadata"]["name"] for t in sts["spec"].get("volumeClaimTemplates", [])]
    check(claims, "StatefulSet: no volumeClaimTemplates (the database would not persist)")
    db_dir = os.path.dirname(cenv.get("PERCH_DB", ""))
    mounts = {m["mountPath"]: m["name"] for m in coord.get("volumeMounts", [])}
    check(mounts.get(db_dir) in claims, f"coordinator: PERCH_DB's dir {db_dir} is not on the PVC")

    # Ports: the coordinator flag, the container port, the Service, the probes.
    port = int(cenv.get("PERCH_METRICS_PORT", "0"))
    cports = {p["name"]: p["containerPort"] for p in coord.get("ports", [])}
    check(cports.get("metrics") == port, f"containerPort metrics {cports} != PERCH_METRICS_PORT {port}")
    check(cenv.get("PERCH_METRICS_ADDRESS") == "0.0.0.0", "metrics must listen on 0.0.0.0 for the kubelet's probes")
    for sp in svc["spec"]["ports"]:
        check(sp["targetPort"] in ("metrics", port), f"Service port targets {sp['targetPort']}")
    # The REST API and dashboard: on, on the pod's loopback only (kubectl port-forward), no
    # Service port or containerPort exposing it.
    api = int(cenv.get("PERCH_API_PORT", "0"))
    check(api > 0, "coordinator: PERCH_API_PORT not set (the REST API and dashboard are off)")
    check(cenv.get("PERCH_API_ADDRESS") == "127.0.0.1", "the API must listen on 127.0.0.1 only")
    check(api not in cports.values() and all(sp.get("port") != api and sp["targetPort"] != api
                                             for sp in svc["spec"]["ports"]),
          "the API port is exposed (containerPort or Service)")
    for probe in ("readinessProbe", "livenessProbe"):
        g = coord.get(probe, {}).get("httpGet")
        check(g is not None and g["path"] == "/healthz", f"coordinator {probe}: not httpGet /healthz")
        check(g["port"] in ("metrics", port), f"coordinator {probe}: port {g['port']}")

    # Cyclone configs: unicast; workers name the Service as their peer, as does PERCH_PEERS.
    wpod = dep["spec"]["template"]["spec"]
    (worker,) = wpod["containers"]
    wenv = env_of(worker)
    check(wenv.get("PERCH_ROLE") == "worker", "worker: PERCH_ROLE")
    check(wenv.get("PERCH_DDS_DOMAIN") == cenv.get("PERCH_DDS_DOMAIN"), "coordinator and workers on different domains")
    croot = cyclone_xml(objs, pod_configmap(cpod, coord, cenv["PERCH_DDS_CONFIG"]))
    wroot = cyclone_xml(objs, pod_configmap(wpod, worker, wenv["PERCH_DDS_CONFIG"]))
    check_cyclone(croot, "coordinator Cyclone config")
    check_cyclone(wroot, "worker Cyclone config")
    service_dns = svc["metadata"]["name"]
    check(service_dns in peers_of(wroot), f"worker peers {peers_of(wroot)} do not name the Service {service_dns}")
    check(wenv.get("PERCH_PEERS") == service_dns, f"worker PERCH_PEERS={wenv.get('PERCH_PEERS')} != {service_dns}")

    # Every PERCH_* variable set is one the entrypoint reads (a typo would be ignored).
    for name in list(cenv) + list(wenv):
        if name.startswith("PERCH_"):
            check(re.search(rf"\b{name}\b", entrypoint_text), f"{name} is not read by the entrypoint")
    images = {c["image"].split(":")[0] for c in (coord, worker)}
    known = {i["name"] for i in docs["kustomization"].get("images", [])}
    check(images <= known, f"images {images} not managed by the kustomization's images {known}")

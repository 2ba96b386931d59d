"""The coordinator's REST API (service/api/API.md) with a real coordinator and real workers
on a loopback DDS domain: every endpoint, the token (printed once, mode 0600, 401 without
it and nothing changes), the same validation and file:line errors as `perch submit`,
malformed JSON, `extends`, oversize bodies, wrong methods and unknown sweeps (a clear 4xx,
nothing stored, the coordinator keeps running), envelope downloads byte-identical to
`perch envelope ID --out`, partial while running, workers with rates, cancel."""

import csv
import io
import json
import os
import re
import stat
import subprocess
import sys
import time

import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from api_client import request, wait_api  # noqa: E402
from harness import check, identical, main  # noqa: E402

BAD = """samples_per_cell: 4
normal_velocity: {min: 0.5, max: 2.0, count: 4}
uncertainty:
  - {parameter: foam.normal_damping, kind: uniform, lower: 3, upper: 1}
"""
FILES = ["envelope.csv", "envelope.csv-metadata.json", "envelope.json", "envelope.svg",
         "envelope.png"]


def sweep_text(src, name, samples, vn_count=36):
    text = open(os.path.join(src, "client/examples/vertical-wall.yaml")).read()
    text = text.replace("name: vertical-wall", f"name: {name}")
    text = re.sub(r"samples_per_cell: \d+", f"samples_per_cell: {samples}", text)
    text = text.replace("count: 36", f"count: {vn_count}")
    return text


def test(c):
    port = 20000 + c.domain
    c.start_coordinator(args=["--api-port", str(port)])
    wait_api(port)
    token_file = c.db + ".api-token"
    mode = stat.S_IMODE(os.stat(token_file).st_mode)
    check(mode == 0o600, f"token file mode {oct(mode)}")
    token = open(token_file).read().strip()
    check(re.fullmatch(r"[0-9a-f]{64}", token), f"token {token!r}")
    log = open(c.coordinator.log_path).read()
    check(log.count(token) == 1 and "shown once" in log, "the new token is not printed once")
    print(f"ok   token made at first start: printed once, {token_file} mode 0600")
    auth = {"Authorization": f"Bearer {token}"}
    yaml_type = {"Content-Type": "application/yaml"}

    r = request(port, "GET", "/api/v1")
    check(r.status == 200 and r.json()["source"] == "coordinator" and not r.json()["read_only"],
          r.body)
    r = request(port, "GET", "/api/v1/openapi.yaml")
    doc = yaml.safe_load(r.body)
    check(r.status == 200 and "/api/v1/sweeps/{id}/events" in doc["paths"], "openapi.yaml")
    check(request(port, "GET", "/api/v1/sweeps").json() == {"sweeps": []}, "sweeps not empty")
    page = request(port, "GET", "/")
    check(page.status == 200 and b"<title>Perch envelopes</title>" in page.body, "dashboard")
    print("ok   GET /, /api/v1, /api/v1/openapi.yaml, /api/v1/sweeps")

    stored = lambda: c.db_query("SELECT COUNT(*) FROM sweeps")[0][0]
    good = sweep_text(c.src, "api-test", 200)
    # Writes without (or with a wrong) token: 401, nothing stored.
    for headers in ({}, {"Authorization": "Bearer " + "0" * 64}, {"Authorization": token}):
        r = request(port, "POST", "/api/v1/sweeps", good, {**yaml_type, **headers})
        check(r.status == 401 and "Bearer" in r.headers.get("www-authenticate", ""),
              f"{headers}: {r.status} {r.body}")
    check(stored() == 0, "a sweep without the token was stored")
    print("ok   submit without / with a wrong token: 401, nothing stored")

    # The same validation and message as perch submit.
    bad_path = c.write_sweep("bad.yaml", BAD)
    cli = c.perch("submit", bad_path, check_rc=False)
    r = request(port, "POST", "/api/v1/sweeps?filename=bad.yaml", BAD, {**yaml_type, **auth})
    check(r.status == 400, f"bad sweep: {r.status} {r.body}")
    cli_msg = cli.stderr.strip().split(": ", 1)[1].replace(c.tmp + "/", "")
    check(r.json()["error"] == cli_msg, f"API {r.json()['error']!r} vs CLI {cli_msg!r}")
    check(r.json()["error"].startswith(
        "bad.yaml:4:5: uncertainty[0]: a uniform distribution needs lower < upper"), r.body)
    print(f"ok   bad sweep: 400 with perch submit's message ({r.json()['error'][:60]}...)")
    cases = [
        ("malformed JSON", "/api/v1/sweeps", '{"name": "x", "samples_per_cell": ',
         {"Content-Type": "application/json"}, 400, "not valid JSON"),
        ("unknown key", "/api/v1/sweeps?filename=s.yaml", good + "colour: blue\n", yaml_type, 400,
         "s.yaml:"),
        ("extends", "/api/v1/sweeps",
         f"extends: {c.src}/client/examples/vertical-wall.yaml\nname: x\n", yaml_type, 400,
         "sweep.yaml:1:10: extends: a sweep submitted over the REST API cannot name other files"),
        ("model_file", "/api/v1/sweeps", good + "model_file: /etc/passwd\n", yaml_type, 400,
         "model_file: a sweep submitted over the REST API cannot name other files"),
        ("empty body", "/api/v1/sweeps", "", yaml_type, 400, "empty body"),
        ("oversize body", "/api/v1/sweeps", "#" * (2 << 20), yaml_type, 413, "too large"),
        ("YAML syntax", "/api/v1/sweeps", "name: [unclosed\n", yaml_type, 400, "sweep.yaml:"),
    ]
    for what, path, body, headers, code, message in cases:
        r = request(port, "POST", path, body, {**headers, **auth})
        check(r.status == code and message in r.json()["error"], f"{what}: {r.status} {r.body[:300]}")
    check(stored() == 0, "a refused sweep was stored")
    print("ok   malformed JSON, unknown key, extends, model_file, empty, oversize (413), YAML "
          "syntax: 4xx naming the problem, nothing stored")

    for method, path, allow in (("DELETE", "/api/v1/sweeps", "GET, POST"),
                                ("PUT", "/api/v1/sweeps/x", "GET"),
                                ("GET", "/api/v1/sweeps/x/cancel", "POST"),
                                ("POST", "/api/v1/workers", "GET"),
                                ("PATCH", "/api/v1/sweeps/x/envelope.csv", "GET")):
        r = request(port, method, path, "", auth)
        check(r.status == 405 and r.headers.get("allow") == allow, f"{method} {path}: {r.status}")
    r = request(port, "GET", "/api/v1/nothing")
    check(r.status == 404 and "no such endpoint" in r.json()["error"], r.body)
    for path in ("/api/v1/sweeps/nope", "/api/v1/sweeps/nope/envelope.csv",
                 "/api/v1/sweeps/nope/events"):
        r = request(port, "GET", path)
        check(r.status == 404 and "no sweep 'nope'" in r.json()["error"], f"{path}: {r.body}")
    r = request(port, "POST", "/api/v1/sweeps/nope/cancel", "", auth)
    check(r.status == 404, f"cancel unknown: {r.status}")
    print("ok   wrong methods: 405 with Allow; unknown endpoint and unknown sweeps: 404")
    check(c.coordinator.alive(), "the coordinator died of bad requests")

    c.start_worker("w1")
    c.start_worker("w2")
    c.wait_workers(2)
    r = request(port, "POST", "/api/v1/sweeps?filename=api-test.yaml", good,
                {**yaml_type, **auth, "X-Perch-Submitter": "tester@lab"})
    check(r.status == 201, f"submit: {r.status} {r.body}")
    sid = r.json()["sweep_id"]
    check(r.headers.get("location") == f"/api/v1/sweeps/{sid}", "Location")
    check(c.db_query("SELECT submitter, state FROM sweeps WHERE sweep_id = ?", sid) ==
          [("tester@lab", "running")], "stored sweep")
    # A partial envelope while it runs: a whole CSV, fewer trajectories than planned.
    partial = None
    for _ in range(200):
        info = request(port, "GET", f"/api/v1/sweeps/{sid}").json()
        if info["state"] != "running":
            break
        if info["trajectories_done"] > 0:
            partial = request(port, "GET", f"/api/v1/sweeps/{sid}/envelope.csv")
            break
        time.sleep(0.02)
    check(info["num_cells"] == 756 and info["samples_per_cell"] == 200 and
          len(info["panels"]) == 1 and info["spec"]["name"] == "api-test" and
          "resolved_model" not in json.dumps(info["spec"]), f"sweep info {str(info)[:300]}")
    for key in ("progress", "trajectories_per_second", "eta_s", "elapsed_s", "submitted",
                "jobs_total", "by_outcome"):
        check(key in info, f"{key} missing")
    if partial is not None:
        rows = list(csv.DictReader(io.StringIO(partial.text())))
        check(len(rows) == 756, "partial CSV rows")
        done = sum(int(row["n"]) for row in rows)
        check(0 < done < 756 * 200 or info["state"] != "running", f"partial n {done}")
        print(f"ok   partial envelope.csv while running: {done} of {756 * 200} trajectories")
    else:
        print("note the sweep finished before a partial envelope was read")

    # Another sweep and a cancel: without the token nothing changes.
    big = sweep_text(c.src, "api-cancel", 5000)
    r = request(port, "POST", "/api/v1/sweeps", big, {**yaml_type, **auth})
    check(r.status == 201, r.body)
    big_id = r.json()["sweep_id"]
    r = request(port, "POST", f"/api/v1/sweeps/{big_id}/cancel", "", {})
    check(r.status == 401, f"cancel without token: {r.status}")
    check(request(port, "GET", f"/api/v1/sweeps/{big_id}").json()["state"] == "running",
          "cancel without the token changed the sweep")
    check(c.db_query("SELECT state FROM sweeps WHERE sweep_id = ?", big_id) == [("running",)],
          "db changed")
    r = request(port, "POST", f"/api/v1/sweeps/{big_id}/cancel", "", auth)
    check(r.status == 200 and r.json()["state"] == "cancelled", f"cancel: {r.body}")
    check(c.db_query("SELECT state FROM sweeps WHERE sweep_id = ?", big_id) == [("cancelled",)],
          "cancel not stored")
    print("ok   cancel: 401 without the token (still running), 200 with it (stored cancelled)")

    w = c.watch(sid)
    check(w.returncode == 0, f"watch {w.returncode} {w.stderr}")
    workers = request(port, "GET", "/api/v1/workers").json()["workers"]
    check(sorted(x["name"] for x in workers) == ["w1", "w2"], f"workers {workers}")
    check(all(x["trajectories_done"] > 0 and x["trajectories_per_second"] >= 0 and x["healthy"]
              for x in workers), f"workers {workers}")
    print("ok   workers: " + ", ".join(f"{x['name']} {x['trajectories_done']} traj "
                                      f"({x['trajectories_per_second']:.0f}/s)" for x in workers))
    listed = request(port, "GET", "/api/v1/sweeps").json()["sweeps"]
    check([s["sweep_id"] for s in listed] == [sid, big_id] and listed[0]["state"] == "complete" and
          listed[0]["progress"] == 1.0 and listed[0]["eta_s"] is None, f"list {listed}")

    # Downloads: the same bytes as perch envelope ID --out (and envelope.csv as perch run's).
    out = c.envelope(sid, os.path.join(c.tmp, "cli"))
    for name in FILES:
        r = request(port, "GET", f"/api/v1/sweeps/{sid}/{name}")
        check(r.status == 200, f"{name}: {r.status}")
        with open(os.path.join(out, name), "rb") as f:
            check(f.read() == r.body, f"{name} differs from perch envelope's")
    check(request(port, "GET", f"/api/v1/sweeps/{sid}/envelope.exe").status == 404, "bad file")
    check(request(port, "GET", f"/api/v1/sweeps/{sid}/envelope.png").headers["content-type"] ==
          "image/png", "png type")
    emb = c.run_embedded(c.write_sweep("api-test.yaml", good), os.path.join(c.tmp, "emb"))
    check(identical(f"{emb}/envelope.csv", f"{out}/envelope.csv"), "not perch run's envelope")
    print("ok   envelope.csv/.csv-metadata.json/.json/.svg/.png byte-identical to perch envelope "
          "--out; envelope.csv identical to perch run's")

    # JSON submits work like YAML ones.
    as_json = json.dumps(yaml.safe_load(sweep_text(c.src, "api-json", 2, vn_count=4)))
    r = request(port, "POST", "/api/v1/sweeps", as_json, {"Content-Type": "application/json", **auth})
    check(r.status == 201, f"JSON submit: {r.status} {r.body}")
    check(c.watch(r.json()["sweep_id"]).returncode == 0, "JSON sweep did not complete")
    print("ok   JSON submit")

    check(c.coordinator.alive() and all(p.alive() for p in c.procs), "a process died")
    health = request(c.metrics_port, "GET", "/healthz")
    check(health.status == 200, "healthz")
    st = c.perch("status")
    check(sid in st.stdout and big_id in st.stdout, "perch status over DDS")
    print("ok   coordinator alive and answering DDS clients throughout")

    # A restarted coordinator keeps its token and prints nothing.
    c.coordinator.stop()
    c.start_coordinator(db=c.db, args=["--api-port", str(port)], name="coordinator2")
    wait_api(port)
    check(open(token_file).read().strip() == token, "token changed at restart")
    check(token not in open(c.coordinator.log_path).read(), "token printed again")
    r = request(port, "POST", f"/api/v1/sweeps/{sid}/cancel", "", auth)
    check(r.status == 200 and r.json()["state"] == "complete", f"after restart: {r.body}")
    os.chmod(token_file, 0o644)
    c.coordinator.stop()
    r3 = subprocess.run([f"{c.bin}/perch-coordinator", "--db", c.db, "--api-port", str(port),
                         "--metrics-port", "0"], capture_output=True, text=True, env=c.env,
                        timeout=60)
    check(r3.returncode == 2 and "chmod 600" in r3.stderr, f"open token file: {r3.stderr}")
    print("ok   restart keeps the token (not printed again); a token file others can read is "
          "refused (exit 2)")

    # TLS when given a certificate: HTTPS answers, plain HTTP does not.
    os.chmod(token_file, 0o600)
    key, cert = os.path.join(c.tmp, "key.pem"), os.path.join(c.tmp, "cert.pem")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt",
                    "ec_paramgen_curve:P-256", "-nodes", "-subj", "/CN=127.0.0.1", "-addext",
                    "subjectAltName=IP:127.0.0.1", "-days", "1", "-keyout", key, "-out", cert],
                   check=True, capture_output=True)
    c.start_coordinator(db=c.db, args=["--api-port", str(port), "--api-cert", cert, "--api-key",
                                       key], name="coordinator-tls")
    import http.client
    import ssl
    ctx = ssl.create_default_context(cafile=cert)
    got = None
    for _ in range(100):
        try:
            conn = http.client.HTTPSConnection("127.0.0.1", port, context=ctx, timeout=5)
            conn.request("GET", f"/api/v1/sweeps/{sid}")
            resp = conn.getresponse()
            got = (resp.status, json.loads(resp.read()))
            conn.close()
            break
        except (OSError, http.client.HTTPException):
            time.sleep(0.1)
    check(got and got[0] == 200 and got[1]["state"] == "complete", f"HTTPS: {got}")
    try:
        plain = request(port, "GET", "/api/v1", timeout=5).status
    except Exception:  # noqa: BLE001 - a TLS port closes on a plain request
        plain = None
    check(plain != 200, "plain HTTP answered on the TLS port")
    print("ok   --api-cert/--api-key: HTTPS with the certificate, plain HTTP refused")


if __name__ == "__main__":
    main(test, "rest-api", 80)

"""perch.Client against a real coordinator and worker (processes on this test's own DDS
domain, loopback Cyclone config), compared with `perch run` of the same sweep."""

import os
import subprocess
import sys
import time

import pandas as pd
import pytest

import perch
from conftest import BIN, SRC, cli, small_sweep_text

sys.path.insert(0, os.path.join(SRC, "tests", "service"))
import harness  # noqa: E402


@pytest.fixture
def cluster():
    c = harness.Cluster("python-client", domain=50)
    os.environ["PERCH_DDS_DOMAIN"] = str(c.domain)
    try:
        yield c
    finally:
        c.stop_all()
        os.environ.pop("PERCH_DDS_DOMAIN", None)


def test_client_submits_watches_and_fetches_the_envelope(cluster, tmp_path):
    cluster.start_coordinator()
    cluster.start_worker("w1", threads=2)
    cluster.wait_workers(1)
    client = perch.Client(domain=cluster.domain, timeout=20)
    workers = client.workers()
    assert list(workers["name"]) == ["w1"]
    sweep = tmp_path / "s.yaml"
    sweep.write_text(small_sweep_text("svc", samples=30))
    sweep_id = client.submit(sweep)
    statuses = list(client.watch(sweep_id, interval=0.2))
    assert statuses[-1]["state"] == "complete"
    assert statuses[-1]["trajectories_done"] == statuses[-1]["trajectories_total"] > 0
    env = client.envelope(sweep_id)
    cli("run", sweep, "--out", tmp_path / "cli", "--quiet")
    pd.testing.assert_frame_equal(env.cells, pd.read_csv(tmp_path / "cli" / "envelope.csv"),
                                  check_exact=True)
    table = client.status()
    assert sweep_id in list(table["sweep_id"])
    assert client.wait(sweep_id).csv_text() == env.csv_text()


def test_client_errors_carry_the_cli_messages(cluster, tmp_path):
    # No coordinator on the domain: the message `perch status` prints.
    client = perch.Client(domain=cluster.domain, timeout=1)
    with pytest.raises(perch.PerchError) as e:
        client.status()
    r = cli("status", "--domain", cluster.domain, "--timeout", 1, check=False)
    assert r.returncode == 1 and r.stderr.strip() == f"perch status: {e.value}"
    assert f"domain {cluster.domain}" in str(e.value)
    # A bad sweep is refused before anything is sent, as by `perch submit`.
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nsamples_per_cell: -3\n")
    with pytest.raises(perch.InputError) as e:
        client.submit(bad)
    r = cli("submit", bad, "--domain", cluster.domain, check=False)
    assert r.returncode == 2 and r.stderr.strip() == f"perch submit: {e.value}"


@pytest.fixture
def api_cluster():
    c = harness.Cluster("python-rest", domain=51)
    try:
        yield c
    finally:
        c.stop_all()


def test_rest_client_submits_follows_events_and_fetches_the_envelope(api_cluster, tmp_path):
    """perch.Client(url) over the coordinator's REST API (service/api/API.md): the same
    envelope as `perch run`, the live change feed ends with every cell at its final count,
    writes need the token and bad input carries the coordinator's message."""
    from api_client import wait_api

    port = 20000 + api_cluster.domain
    api_cluster.start_coordinator(args=["--api-port", str(port)])
    wait_api(port)
    api_cluster.start_worker("w1", threads=2)
    api_cluster.wait_workers(1)
    url = f"http://127.0.0.1:{port}"
    sweep = tmp_path / "s.yaml"
    # Self-contained (the API refuses `extends`: it would read the coordinator's files).
    sweep.write_text("name: rest\nseed: 7\nsamples_per_cell: 30\nconfigurations: [vertical]\n"
                     "normal_velocity: {min: 0.4, max: 3.2, count: 8}\n"
                     "tangential_velocity: {min: 0.0, max: 1.0, count: 3}\n"
                     "scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2.0}\n")
    # Without the token: refused before anything is sent, nothing stored.
    anonymous = perch.Client(url)
    assert "RestClient" in type(anonymous).__name__ and "REST API" in repr(anonymous)
    with pytest.raises(perch.InputError, match="token"):
        anonymous.submit(sweep)
    with pytest.raises(perch.InputError, match="HTTP 401"):
        perch.Client(url, token="0" * 64).submit(sweep)
    assert anonymous.status().empty
    client = perch.Client(url, token_file=api_cluster.db + ".api-token")
    assert list(client.workers()["name"]) == ["w1"]
    sweep_id = client.submit(sweep)
    # The live feed: cells as they change, then `end`; the last value of every cell is the
    # final envelope's.
    last = {}
    kinds = []
    for event, ident, data in client.events(sweep_id):
        kinds.append(event)
        if event == "cells":
            assert ident is not None
            for c in data["cells"]:
                last[c["cell"]] = c["n"]
    assert kinds[-1] == "end" and "cells" in kinds
    env = client.envelope(sweep_id)
    cli("run", sweep, "--out", tmp_path / "cli", "--quiet")
    expected = pd.read_csv(tmp_path / "cli" / "envelope.csv")
    pd.testing.assert_frame_equal(env.cells, expected, check_exact=True)
    assert len(last) == len(expected) and set(last.values()) == {30}
    status = client.status(sweep_id)
    assert status["state"] == "complete"
    assert status["trajectories_done"] == status["trajectories_total"] == 30 * len(expected)
    assert sweep_id in list(client.status()["sweep_id"])
    assert client.wait(sweep_id).csv_text() == env.csv_text()
    # A bad sweep: the CLI's message, checked here before anything is sent.
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nsamples_per_cell: -3\n")
    with pytest.raises(perch.InputError) as e:
        client.submit(bad)
    r = cli("submit", bad, "--domain", api_cluster.domain, check=False)
    assert r.returncode == 2 and r.stderr.strip() == f"perch submit: {e.value}"
    # An unknown sweep: the API's 404 message.
    with pytest.raises(perch.InputError, match="HTTP 404"):
        client.status("no-such-sweep")
    assert len(client.status()) == 1  # nothing else was stored


def test_rest_client_inlines_extends_model_file_and_set(api_cluster, tmp_path):
    """A sweep that `extends` another file and names a `model_file` (which the API refuses
    as text: they would be read on the coordinator's machine) is read here by the CLI's
    loader and sent resolved, as `perch submit` sends it over DDS: the coordinator's
    envelope equals `perch run --set` of the same file, value for value."""
    from api_client import request, wait_api

    port = 20000 + api_cluster.domain
    api_cluster.start_coordinator(args=["--api-port", str(port)])
    wait_api(port)
    api_cluster.start_worker("w1", threads=2)
    api_cluster.wait_workers(1)
    (tmp_path / "stiff-foam.yaml").write_text("foam:\n  stiffness: 200\n")
    sweep = tmp_path / "inlined.yaml"
    sweep.write_text(small_sweep_text("inlined", samples=10, vn_count=6, vt_count=2,
                                      extra="model_file: stiff-foam.yaml\n"))
    token = open(api_cluster.db + ".api-token").read().strip()
    # The raw API refuses the text, naming the key and line.
    r = request(port, "POST", "/api/v1/sweeps?filename=inlined.yaml", sweep.read_text(),
                {"Authorization": f"Bearer {token}", "Content-Type": "application/yaml"})
    assert r.status == 400 and r.json()["error"].startswith("inlined.yaml:1:10: extends:"), r.body
    client = perch.Client(f"http://127.0.0.1:{port}", token=token)
    sweep_id = client.submit(sweep, set={"body.mass": 0.13})
    env = client.wait(sweep_id, interval=0.2)
    cli("run", sweep, "--set", "body.mass=0.13", "--out", tmp_path / "cli", "--quiet")
    expected = pd.read_csv(tmp_path / "cli" / "envelope.csv")
    pd.testing.assert_frame_equal(env.cells, expected, check_exact=True)
    # The model file changed the envelope (the test would prove nothing otherwise).
    without = tmp_path / "without.yaml"
    without.write_text(small_sweep_text("inlined", samples=10, vn_count=6, vt_count=2))
    cli("run", without, "--set", "body.mass=0.13", "--out", tmp_path / "without",
        "--quiet")
    assert not env.cells.equals(pd.read_csv(tmp_path / "without" / "envelope.csv"))
    # A bad model file is reported here with its file:line, before anything is sent.
    (tmp_path / "stiff-foam.yaml").write_text("foam:\n  stiffnes: 200\n")
    with pytest.raises(perch.InputError) as e:
        client.submit(sweep)
    r = cli("submit", sweep, "--domain", api_cluster.domain, check=False)
    assert r.returncode == 2 and r.stderr.strip() == f"perch submit: {e.value}"
    assert "stiff-foam.yaml:2:3" in str(e.value)
    assert len(client.status()) == 1

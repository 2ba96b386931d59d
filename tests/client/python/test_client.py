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
    with pytest.raises(NotImplementedError):
        perch.Client("http://127.0.0.1:8080")

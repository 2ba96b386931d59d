"""client/examples/python/fig9_fig11.py runs as a script and writes its figures."""

import json
import os
import subprocess
import sys

import pandas as pd

from conftest import SRC

SCRIPT = os.path.join(SRC, "client", "examples", "python", "fig9_fig11.py")


def test_example_reproduces_fig9_and_fig11(tmp_path):
    env = dict(os.environ, PERCH_EXAMPLE_SAMPLES="2", PERCH_EXAMPLE_THREADS="2")
    r = subprocess.run([sys.executable, SCRIPT, str(tmp_path)], capture_output=True, text=True,
                       env=env, timeout=900)
    assert r.returncode == 0, r.stderr + r.stdout
    for name in ("fig9.png", "fig11.png"):
        assert (tmp_path / name).stat().st_size > 20_000, name
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["fig9_panels"][0].startswith("vertical") and len(s["fig9_panels"]) == 3
    assert all(n > 0 for n in s["fig9_success_cells"])
    # Fig. 11's direction (README: 2x normal damping gains 71 cells and loses 32 at 20
    # samples, the maximum perching speed 2.6 -> 3.0 m/s): more gained than lost.
    assert s["fig11_cells_gained"] > s["fig11_cells_lost"], s
    assert s["fig11_max_perch_vn"][1] > s["fig11_max_perch_vn"][0], s


def test_example_cells_are_notebook_cells():
    text = open(SCRIPT).read()
    assert text.count("# %%") >= 6

"""perch.synth and perch.calibrate against `perch synth` / `perch calibrate` of the same
build (tiny campaigns: calibration is the slow part of the suite)."""

import json

import pandas as pd
import pytest

import perch
from conftest import SRC, cli, cli_error

DESIGN = f"{SRC}/client/examples/calibration-design-small.yaml"


def test_synth_writes_what_perch_synth_writes(tmp_path):
    cli("synth", "--design", DESIGN, "--effect", "pad_slip.max_travel=0.004", "--seed", 3,
        "--trials", 3, "--out", tmp_path / "cli.csv")
    df = perch.synth(DESIGN, effects=["pad_slip.max_travel=0.004"], seed=3, trials=3,
                     out=tmp_path / "py.csv")
    assert (tmp_path / "py.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    pd.testing.assert_frame_equal(df, pd.read_csv(tmp_path / "cli.csv", comment="#"),
                                  check_exact=True)
    summary = df.attrs["summary"]
    assert summary["trials"] == len(df) == 24 * 3
    assert summary["by_class"]["success"] == (df["outcome"] == "success").sum()
    assert set(df["outcome"]) > {"success"}  # perches and failures
    other = perch.synth(DESIGN, seed=4, trials=3)
    assert not other["outcome"].equals(df["outcome"])  # the seed matters


def test_synth_bad_input_raises_the_cli_message(tmp_path):
    with pytest.raises(perch.InputError) as e:
        perch.synth(DESIGN, effects=["no_such_effect"], out=tmp_path / "x.csv")
    assert str(e.value) == cli_error("synth", "--design", DESIGN, "--effect", "no_such_effect",
                                     "--out", tmp_path / "y.csv")


def test_calibrate_score_only_equals_cli(tmp_path):
    trials = perch.synth(DESIGN, seed=5, trials=2, out=tmp_path / "trials.csv")
    cli("calibrate", "--measured", tmp_path / "trials.csv", "--out", tmp_path / "cli",
        "--score-only", "--samples", 16, "--quiet")
    expected = json.loads((tmp_path / "cli" / "calibration.json").read_text())
    r = perch.calibrate(trials, out=tmp_path / "py", score_only=True, samples=16)
    for key in ("deviance", "log_loss", "lapse", "log_likelihood"):
        assert r.json[key] == expected[key], key
    assert "score only" in repr(r)


def test_calibrate_names_a_hidden_effect_like_the_cli(tmp_path):
    perch.synth(DESIGN, effects=["pad_slip.max_travel=0.004"], seed=1, trials=6,
                out=tmp_path / "trials.csv")
    args = dict(samples=24, bootstrap=20, candidates=["pad_slip", "latch_bounce"],
                base_shifts=["none"], envelopes=False, threads=2)
    cli("calibrate", "--measured", tmp_path / "trials.csv", "--out", tmp_path / "cli",
        "--samples", 24, "--bootstrap", 20, "--candidates", "pad_slip", "latch_bounce",
        "--base-shifts", "none", "--no-envelopes", "--threads", 2, "--quiet")
    expected = json.loads((tmp_path / "cli" / "calibration.json").read_text())
    lines = []
    r = perch.calibrate(tmp_path / "trials.csv", out=tmp_path / "py", log=lines.append, **args)
    assert lines  # the progress lines reached Python
    expected.pop("timing_s")
    got = dict(r.json)
    got.pop("timing_s")
    assert got == expected
    assert r.verdict == expected["verdict"] == "named"
    assert r.effect == expected["effect"] == "pad_slip"
    travel = r.parameters.set_index("name").loc["pad_slip.max_travel"]
    assert travel.interval95_lo < 0.004 < travel.interval95_hi  # the hidden value
    assert list(r.parameters["name"]) == [p["name"] for p in expected["parameters"]]
    assert r.gap_before == expected["gap_before"] and r.gap_after == expected["gap_after"]
    assert "verdict" in (tmp_path / "py" / "calibration.json").read_text()
    assert r.report.startswith("#")
    assert r.verdict in repr(r)


def test_calibrate_bad_trials_raise_file_and_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("configuration,normal_velocity_m_s,tangential_velocity_m_s,outcome\n"
                   "vertical,1.4,0.3,success\nvertical,abc,0.3,success\n")
    with pytest.raises(perch.InputError) as e:
        perch.calibrate(bad, out=tmp_path / "out", score_only=True)
    assert f"{bad}:3" in str(e.value)
    assert str(e.value) == cli_error("calibrate", "--measured", bad, "--out", tmp_path / "o",
                                     "--score-only")


# Ctrl-C: a real SIGINT to a child process running perch.synth / perch.calibrate (as the
# perch.run test does). The work stops at its next trajectory, KeyboardInterrupt is raised,
# nothing half-written is left, and the next call in the same process runs normally.
INTERRUPT_CHILD = r"""
import json, os, sys, time
import perch
what, design, out = sys.argv[1], sys.argv[2], sys.argv[3]
def started(line=None):
    if not getattr(started, "said", False):
        started.said = True
        print("started", flush=True)
t0 = time.time()
try:
    if what == "synth":
        started()
        perch.synth(design, seed=2, trials=20000, out=os.path.join(out, "big.csv"))
    else:
        perch.calibrate(os.path.join(out, "trials.csv"), out=os.path.join(out, "cal"),
                        samples=4000, bootstrap=50, candidates=["pad_slip"],
                        base_shifts=["none"], envelopes=False, log=started)
    print(json.dumps({"interrupted": False}), flush=True)
except KeyboardInterrupt as e:
    stopped = time.time() - t0
    # The same process goes on: a small synth equal to the CLI's.
    perch.synth(design, seed=3, trials=2, out=os.path.join(out, "after.csv"))
    print(json.dumps({"interrupted": True, "is_keyboard": type(e) is KeyboardInterrupt,
                      "seconds": stopped}), flush=True)
"""


def _interrupt(tmp_path, what):
    import signal
    import subprocess
    import sys
    import time

    child = subprocess.Popen([sys.executable, "-c", INTERRUPT_CHILD, what, DESIGN,
                              str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    try:
        assert child.stdout.readline().strip() == "started", child.stderr.read()
        time.sleep(1.0)  # well inside the work (it takes minutes uninterrupted)
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=120)
    finally:
        child.kill()
    assert child.returncode == 0, err
    r = json.loads(out.strip().splitlines()[-1])
    assert r["interrupted"] and r["is_keyboard"], r
    cli("synth", "--design", DESIGN, "--seed", 3, "--trials", 2, "--out", tmp_path / "cli.csv")
    assert (tmp_path / "after.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    print(f"\n{what}: KeyboardInterrupt {r['seconds']:.1f} s after the start")
    return r


def test_ctrl_c_stops_synth_cleanly(tmp_path):
    _interrupt(tmp_path, "synth")
    assert not (tmp_path / "big.csv").exists()  # no partial trials file


def test_ctrl_c_stops_calibrate_cleanly(tmp_path):
    perch.synth(DESIGN, effects=["pad_slip.max_travel=0.004"], seed=1, trials=4,
                out=tmp_path / "trials.csv")
    _interrupt(tmp_path, "calibrate")
    assert not (tmp_path / "cal" / "calibration.json").exists()  # no result written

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

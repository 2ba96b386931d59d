"""perch.simulate and perch.params against the command line (`perch simulate --json`,
`--trace`, `perch params --json`) run as real processes of the same build."""

import io
import json
import math

import numpy as np
import pandas as pd
import pytest

import perch
from conftest import cli, cli_error


def test_figures_equal_cli_json():
    cases = [dict(surface="vertical", vn=1.4, vt=0.3),
             dict(surface="inverted", vn=1.2, vt=0.0),
             dict(surface="135", vn=2.0, vt=0.5, pitch=20, gripper="microspine"),
             dict(surface="vertical", vn=2.8, vt=0.3, set={"foam.normal_damping": 4.2}),
             dict(surface="vertical", vn=2.9, vt=0.3),
             dict(surface="vertical", vn=0.3, vt=0.0)]
    seen = set()
    for case in cases:
        args = ["simulate", "--json", "--surface", case["surface"], "--vn", case["vn"],
                "--vt", case["vt"]]
        if "pitch" in case:
            args += ["--pitch", case["pitch"]]
        if "gripper" in case:
            args += ["--gripper", case["gripper"]]
        for k, v in case.get("set", {}).items():
            args += ["--set", f"{k}={v}"]
        expected = json.loads(cli(*args).stdout)
        r = perch.simulate(**case)
        assert r.json == expected
        assert r.outcome == expected["outcome"]
        for key, value in expected["figures"].items():
            got = r.figures[key]
            assert (math.isnan(got) if value is None else got == value), key
        seen.add(r.outcome)
    # The cases cover a perch and a failure, so equality is not of two constant answers.
    assert "success" in seen and len(seen) >= 2, seen


def test_result_attributes_and_repr():
    r = perch.simulate(vn=1.4, vt=0.3)
    assert r.success and r.outcome == "success"
    assert r.latch_time_s == r.figures["latch_time_s"] and r.latch_time_s > 0
    text = repr(r)
    assert "success" in text and "latch" in text and "ms" in text
    slow = perch.simulate(vn=0.3)
    assert slow.outcome == "no_latch" and math.isnan(slow.latch_time_s)
    assert "units" in perch.simulate.__doc__ or "m/s" in perch.simulate.__doc__


def test_trace_equals_cli_trace_csv(tmp_path):
    csv = tmp_path / "run.csv"
    cli("simulate", "--vn", "1.4", "--vt", "0.3", "--trace", csv)
    expected = pd.read_csv(csv, comment="#")
    r = perch.simulate(vn=1.4, vt=0.3, trace=True)
    df = r.trace.to_dataframe()
    assert list(df.columns) == list(expected.columns)
    assert len(df) == len(expected) > 10
    assert list(df["phase"].astype(str)) == list(expected["phase"])
    # Every value, printed with the CSV's formats (TRACE_FORMAT.md: %.6f time, %.9g state,
    # %.6g forces), is the CSV's text.
    lines = [line for line in csv.read_text().splitlines() if not line.startswith("#")][1:]
    formats = ["%.6f"] + ["%.9g"] * 6 + ["%s"] + ["%.6g"] * (len(df.columns) - 8)
    for line, row in zip(lines, df.itertuples(index=False)):
        assert ",".join(f % v for f, v in zip(formats, row)) == line
    # A real trajectory: the sensor sees the landing.
    assert r.trace.sensor_normal.max() > 1.0


def test_trace_arrays_are_views_without_copies():
    r = perch.simulate(vn=1.4, vt=0.3, trace=True)
    values = r.trace.values
    assert values.dtype == np.float64 and values.shape[1] == len(perch.Trace.columns)
    assert not values.flags.owndata  # owned by the C++ buffer the simulator filled
    df = r.trace.to_dataframe()
    assert np.shares_memory(df["sensor_normal"].to_numpy(), values)
    assert np.shares_memory(r.trace.t, values)
    assert r.trace.t[0] == 0 and np.all(np.diff(r.trace.t) >= 0)
    assert perch.simulate(vn=1.4).trace is None


def test_effects_switch_on_a_library_effect():
    # Section III-C's slip: high v_t at low v_n drags the pads before they grip.
    base = perch.simulate(vn=1.0, vt=0.6)
    slip = perch.simulate(vn=1.0, vt=0.6, effects=["pad_slip"])
    via_set = perch.simulate(vn=1.0, vt=0.6, set={"effects.pad_slip.enabled": True})
    assert slip.json == via_set.json
    assert (base.outcome, slip.outcome) == ("success", "slip")


@pytest.mark.parametrize("kwargs,cli_args", [
    (dict(vn=-1.0), ["--vn=-1"]),
    (dict(vn=1.4, surface="sideways"), ["--vn", "1.4", "--surface", "sideways"]),
    (dict(vn=1.4, set=["foam.no_such_key=3"]), ["--vn", "1.4", "--set", "foam.no_such_key=3"]),
    (dict(vn=1.4, set={"body.mass": 1000}), ["--vn", "1.4", "--set", "body.mass=1000"]),
    (dict(vn=1.4, effects=["no_such_effect"]), None),
])
def test_bad_input_raises_the_cli_message(kwargs, cli_args):
    with pytest.raises(perch.InputError) as e:
        perch.simulate(**kwargs)
    assert isinstance(e.value, ValueError)
    if cli_args is not None:
        assert str(e.value) == cli_error("simulate", *cli_args)
    else:
        assert "no_such_effect" in str(e.value) and "pad_slip" in str(e.value)


def test_model_file_error_names_file_and_line(tmp_path):
    model = tmp_path / "gear.yaml"
    model.write_text("foam:\n  normal_damping: 2.0\n  no_such_key: 1\n")
    with pytest.raises(perch.InputError) as e:
        perch.simulate(vn=1.4, model=model)
    message = str(e.value)
    assert f"{model}:3" in message
    assert message == cli_error("simulate", "--vn", "1.4", "--model", model)


def test_params_equal_cli_params_json():
    expected = json.loads(cli("params", "--json").stdout)["parameters"]
    df = perch.params()
    assert list(df.index) == [p["name"] for p in expected]
    for p in expected:
        row = df.loc[p["name"]]
        assert row["value"] == p["value"] and row["default"] == p["default"], p["name"]
        assert row["unit"] == (p["unit"] or "")
        assert (math.isnan(row["min"]) if p["min"] is None else row["min"] == p["min"])
        assert row["description"] == p["doc"]
    mass = df.loc["body.mass"]
    assert (mass["value"], mass["unit"], mass["min"], mass["max"]) == (0.12, "kg", 0.005, 10)
    assert not df["changed"].any()


def test_params_prefix_and_overrides():
    foam = perch.params("foam", set={"foam.normal_damping": 4.2})
    assert all(name.startswith("foam") for name in foam.index)
    assert foam.loc["foam.normal_damping", "value"] == 4.2
    assert foam.loc["foam.normal_damping", "default"] == 2.1
    assert foam.loc["foam.normal_damping", "changed"]
    assert foam["changed"].sum() == 1
    with pytest.raises(perch.InputError):
        perch.params("no_such_prefix")


def test_model_as_a_dict_equals_the_file(tmp_path):
    overlay = {"foam": {"normal_damping": 4.2}, "gripper": {"preset": "microspine"}}
    path = tmp_path / "gear.yaml"
    path.write_text("foam:\n  normal_damping: 4.2\ngripper:\n  preset: microspine\n")
    from_dict = perch.simulate(vn=2.8, vt=0.3, model=overlay)
    from_file = perch.simulate(vn=2.8, vt=0.3, model=path)
    assert from_dict.json == from_file.json
    assert from_dict.json == json.loads(cli("simulate", "--vn", 2.8, "--vt", 0.3, "--model",
                                            path, "--json").stdout)
    assert from_dict.json != perch.simulate(vn=2.8, vt=0.3).json  # the overlay mattered
    p = perch.params("foam.normal_damping", model=overlay)
    assert p.loc["foam.normal_damping", "value"] == 4.2 and p["changed"].all()


def test_model_dict_errors_are_the_files_with_its_name():
    # The same checks and messages as a file, the dict called `model` (its lines are those
    # of json.dumps(model, indent=2)).
    with pytest.raises(perch.InputError) as e:
        perch.simulate(vn=1.4, model={"foam": {"normal_damping": 2.0, "no_such_key": 1}})
    message = str(e.value)
    assert message.startswith("model:4:") and "no_such_key" in message, message
    with pytest.raises(perch.InputError) as e:
        perch.simulate(vn=1.4, model={"body": {"mass": 1000}})
    assert "body.mass" in str(e.value) and "model" in str(e.value)


def test_model_dict_error_equals_the_cli_for_the_same_text(tmp_path):
    overlay = {"foam": {"normal_damping": 2.0, "no_such_key": 1}}
    path = tmp_path / "model"  # the dict's text as a file named like the dict
    path.write_text(json.dumps(overlay, indent=2))
    with pytest.raises(perch.InputError) as e:
        perch.simulate(vn=1.4, model=overlay)
    expected = cli_error("simulate", "--vn", "1.4", "--model", "model", cwd=tmp_path)
    assert str(e.value) == expected


def test_effects_library_equals_perch_effects_json():
    expected = json.loads(cli("effects", "--json").stdout)["effects"]
    df = perch.effects()
    assert list(dict.fromkeys(df["effect"])) == [e["name"] for e in expected]
    rows = df.set_index(["effect", "parameter"])
    for e in expected:
        for p in e["parameters"]:
            row = rows.loc[(e["name"], p["name"])]
            assert (row["unit"], row["min"], row["max"], row["typical"]) == \
                (p["unit"], p["range"][0], p["range"][1], p["typical"]), (e["name"], p["name"])
            assert row["description"] == p["doc"]
            assert row["effect_description"] == e["doc"]
            assert row["changes_outcomes"] == e["changes_outcomes"]
    slip = perch.effects("pad_slip")
    assert set(slip["effect"]) == {"pad_slip"} and "max_travel" in set(slip["parameter"])
    with pytest.raises(perch.InputError, match="pad_slip"):
        perch.effects("no_such_effect")

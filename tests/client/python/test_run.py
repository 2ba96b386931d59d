"""perch.run, Envelope and read_envelope against `perch run` / `perch compare` outputs of
the same build, written by real processes."""

import json
import os

import matplotlib
import pandas as pd
import pytest

matplotlib.use("Agg")

import perch
from conftest import SRC, cli, cli_error, small_sweep_text

FILES = ["envelope.csv", "envelope.csv-metadata.json", "envelope.json", "envelope.svg",
         "envelope.png"]


@pytest.fixture(scope="module")
def fig9(tmp_path_factory):
    """A small three-configuration sweep run by the CLI and by the package."""
    tmp = tmp_path_factory.mktemp("fig9")
    sweep = tmp / "fig9.yaml"
    sweep.write_text(small_sweep_text("fig9-small", ("vertical", "vertical-20deg", "inverted")))
    cli("run", sweep, "--out", tmp / "cli", "--threads", 2, "--quiet")
    env = perch.run(sweep, threads=2, progress=False)
    return sweep, tmp / "cli", env


def test_cells_equal_cli_envelope_csv(fig9):
    _, cli_dir, env = fig9
    expected = pd.read_csv(cli_dir / "envelope.csv")
    pd.testing.assert_frame_equal(env.cells, expected, check_exact=True)
    assert env.csv_text() == (cli_dir / "envelope.csv").read_text()
    # Not a degenerate envelope: perches and failures of several kinds.
    assert 0 < (env.cells["p_hat"] >= 0.5).sum() < len(env.cells)
    assert env.cells["dominant_failure"].nunique() >= 2
    assert env.complete and env.trajectories == len(expected) * 6


def test_save_writes_the_same_files_as_perch_run(fig9, tmp_path):
    _, cli_dir, env = fig9
    env.save(tmp_path / "py")
    for name in FILES:
        assert (tmp_path / "py" / name).read_bytes() == (cli_dir / name).read_bytes(), name
    # As perch run --out: a directory holding something else is refused unless force.
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(perch.InputError):
        env.save(other)
    env.save(other, force=True)
    assert (other / "envelope.csv").read_bytes() == (cli_dir / "envelope.csv").read_bytes()


def test_read_envelope_of_cli_output(fig9):
    _, cli_dir, env = fig9
    read = perch.read_envelope(cli_dir)
    pd.testing.assert_frame_equal(read.cells, pd.read_csv(cli_dir / "envelope.csv"),
                                  check_exact=True)
    assert read.provenance == env.provenance
    prov = json.loads((cli_dir / "envelope.json").read_text())["provenance"]
    assert read.provenance == prov
    with pytest.raises(perch.InputError):
        perch.read_envelope(cli_dir / "nothing-here")


def test_panels_match_perch_envelope_json(fig9):
    _, cli_dir, env = fig9
    expected = json.loads(cli("envelope", cli_dir, "--json").stdout)
    panels = env.panels
    assert list(panels["panel"]) == [p["panel"] for p in expected]
    for row, e in zip(panels.itertuples(), expected):
        assert row.cells == e["cells"] and row.success_cells == e["success_cells"]
        assert row.uncertain_cells == e["uncertain_cells"]
        assert row.success_area_m2_s2 == pytest.approx(e["success_area"], abs=0)
        assert row.min_perch_vn_m_s == e["min_perch_vn"]
    assert set(panels["configuration"]) == {"vertical", "vertical-20deg", "inverted"}
    text = repr(env)
    assert "fig9-small" in text and "area" in text and "complete" in text


def test_sweep_as_yaml_string_and_dict_equal_the_file(fig9):
    sweep, _, env = fig9
    from_text = perch.run(sweep.read_text(), threads=1, progress=False)
    assert from_text.csv_text() == env.csv_text()
    as_dict = {"extends": f"{SRC}/client/examples/vertical-wall.yaml", "name": "fig9-small",
               "configurations": ["vertical", "vertical-20deg", "inverted"],
               "samples_per_cell": 6,
               "normal_velocity": {"min": 0.4, "max": 3.2, "count": 8},
               "tangential_velocity": {"min": 0.0, "max": 1.0, "count": 3}}
    assert perch.run(as_dict, threads=2, progress=False).csv_text() == env.csv_text()


def test_progress_callback_and_default_printer(fig9, capfd):
    sweep, _, env = fig9
    reports = []
    perch.run(sweep, threads=2, progress=reports.append, progress_interval=0.01)
    assert reports, "no progress reported"
    assert all(isinstance(p, perch.Progress) for p in reports)
    dones = [p.done for p in reports]
    assert dones == sorted(dones) and dones[-1] <= reports[-1].total == env.trajectories
    assert sum(reports[-1].by_outcome.values()) == reports[-1].done
    perch.run(sweep, threads=1, progress=True)
    err = capfd.readouterr().err
    assert "traj" in err and "success" in err


def test_compare_equals_perch_compare(tmp_path):
    base = tmp_path / "base.yaml"
    base.write_text(small_sweep_text("base", vn_count=10, samples=8))
    new = tmp_path / "new.yaml"
    new.write_text(f"extends: {base}\nname: damped\n"
                   "uncertainty:\n"
                   "  - {parameter: foam.normal_damping, kind: log_normal, median: 4.2, "
                   "log_sd: 0.15}\n")
    cli("run", base, "--out", tmp_path / "b", "--quiet")
    cli("run", new, "--out", tmp_path / "n", "--quiet")
    cli("compare", tmp_path / "b", tmp_path / "n", "--out", tmp_path / "cmp")
    expected = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    cmp = perch.read_envelope(tmp_path / "b").compare(perch.run(new, progress=False))
    assert cmp.text == (tmp_path / "cmp" / "compare.txt").read_text()
    for row, e in zip(cmp.panels.itertuples(), expected["panels"]):
        assert (row.cells_gained, row.cells_lost) == (e["cells_gained"], e["cells_lost"])
        assert row.new_success_area == e["new_success_area"]
    assert len(cmp.gained) == sum(len(e["gained"]) for e in expected["panels"])
    assert len(cmp.gained) + len(cmp.lost) > 0  # 2x damping moves the boundary
    assert "+" in repr(cmp)
    with pytest.raises(perch.InputError):  # grids differ
        other = perch.run(small_sweep_text("other", vn_count=5, samples=2), progress=False)
        perch.read_envelope(tmp_path / "b").compare(other)


def test_plot_draws_every_cell(fig9, tmp_path):
    _, _, env = fig9
    fig = env.plot()
    assert len(fig.axes) == 3
    cells_per_panel = env.panels["cells"].tolist()
    for ax, n in zip(fig.axes, cells_per_panel):
        assert len(ax.patches) >= n  # one rectangle per cell (+ uncertain outlines)
        assert "v_n" in ax.get_xlabel()
    fig.savefig(tmp_path / "fig9.png")
    assert (tmp_path / "fig9.png").stat().st_size > 10_000
    import matplotlib.pyplot as plt

    fig2, ax = plt.subplots()
    assert env.plot(ax=ax, panel="inverted") is fig2
    assert ax.get_title().startswith("inverted")


def test_bad_sweep_raises_the_cli_message_with_file_and_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nsamples_per_cell: 4\nnormal_velocity: {min: 0.5, max: 2, count: 3}\n"
                   "tangential_velocity: {values: [0]}\nuncertainty:\n"
                   "  - {parameter: foam.no_such, kind: normal, mean: 1, sd: 0.1}\n")
    with pytest.raises(perch.InputError) as e:
        perch.run(bad, progress=False)
    assert str(e.value) == cli_error("run", bad, "--out", tmp_path / "out")
    assert f"{bad}:6" in str(e.value)
    with pytest.raises(perch.InputError) as e:
        perch.run(bad.read_text(), progress=False)
    assert str(e.value).startswith("<string>:6")
    with pytest.raises(perch.InputError) as e:
        perch.run("name: x\nsamples_per_cell: [\n", progress=False)
    assert "<string>:" in str(e.value) and "not valid YAML" in str(e.value)
    with pytest.raises(perch.InputError) as e:
        perch.run(tmp_path / "missing.yaml", progress=False)
    assert str(e.value) == cli_error("run", tmp_path / "missing.yaml", "--out", tmp_path / "o")

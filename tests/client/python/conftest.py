"""Shared fixtures of the Python package's tests: the `perch` binary of the same build (to
compare the package with the command line on real processes and files) and small sweeps."""

import os
import subprocess

import pytest

SRC = os.environ.get("PERCH_SRC", os.path.abspath(os.path.join(os.path.dirname(__file__),
                                                               "../../..")))
BIN = os.environ.get("PERCH_BIN", os.path.join(SRC, "build", "bin"))


def cli(*args, check=True, **kw):
    """Runs the `perch` binary; returns the CompletedProcess (text)."""
    r = subprocess.run([os.path.join(BIN, "perch")] + [str(a) for a in args],
                       capture_output=True, text=True, **kw)
    if check and r.returncode != 0:
        raise AssertionError(f"perch {' '.join(map(str, args))} exited {r.returncode}:\n"
                             f"{r.stderr}{r.stdout}")
    return r


def cli_error(command, *args, **kw):
    """The message the CLI prints for bad input (exit 2), without 'perch COMMAND: '."""
    r = cli(command, *args, check=False, **kw)
    assert r.returncode == 2, (r.returncode, r.stderr)
    prefix = f"perch {command}: "
    assert r.stderr.startswith(prefix), r.stderr
    return r.stderr[len(prefix):].rstrip("\n")


def small_sweep_text(name="small", configurations=("vertical",), samples=6, vn_count=8,
                     vt_count=3, extra=""):
    """A small copy of the main job (same model, uncertainty and scatter)."""
    return (f"extends: {SRC}/client/examples/vertical-wall.yaml\n"
            f"name: {name}\n"
            f"configurations: [{', '.join(configurations)}]\n"
            f"samples_per_cell: {samples}\n"
            f"normal_velocity: {{min: 0.4, max: 3.2, count: {vn_count}}}\n"
            f"tangential_velocity: {{min: 0.0, max: 1.0, count: {vt_count}}}\n" + extra)


@pytest.fixture
def small_sweep(tmp_path):
    path = tmp_path / "small.yaml"
    path.write_text(small_sweep_text())
    return path

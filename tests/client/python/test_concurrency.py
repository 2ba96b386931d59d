"""perch.run releases the GIL (two Python threads run sweeps at the same time; a Python
thread keeps running beside a sweep) and stops cleanly on a real SIGINT (Ctrl-C)."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import perch
from conftest import small_sweep_text

# ~10,000 trajectories: long enough to overlap and to be interrupted, short for the suite.
SWEEP = small_sweep_text("concurrent", samples=200, vn_count=12, vt_count=4)


def test_two_python_threads_run_sweeps_concurrently():
    barrier = threading.Barrier(2)
    results, reports, errors = {}, {"a": [], "b": []}, []

    def work(name):
        try:
            sweep = perch.load_sweep(SWEEP)
            barrier.wait()
            results[name] = perch.run(
                sweep, threads=1, progress_interval=0.02,
                progress=lambda p: reports[name].append((time.time(), p.done, p.total)))
        except Exception as e:  # reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(n,)) for n in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    a, b = results["a"], results["b"]
    # The C++ runs' own start and end times overlap ...
    start, end = max(a.started_at, b.started_at), min(a.finished_at, b.finished_at)
    assert start < end, (a.started_at, a.finished_at, b.started_at, b.finished_at)
    # ... and each advanced while the other was running (progress reported in between).
    for name in ("a", "b"):
        inside = [done for t, done, total in reports[name] if start < t < end and 0 < done < total]
        assert len(set(inside)) >= 2, (name, reports[name][:5], start, end)
    # Concurrency changes nothing in the result.
    assert a.csv_text() == b.csv_text()
    print(f"\nconcurrent: a {a.trajectories / a.seconds:,.0f} traj/s, "
          f"b {b.trajectories / b.seconds:,.0f} traj/s")


def test_a_python_thread_runs_while_a_sweep_simulates():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.time())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        env = perch.run(SWEEP, threads=2, progress=False)
    finally:
        stop.set()
        t.join()
    third = (env.finished_at - env.started_at) / 3
    middle = [x for x in ticks if env.started_at + third < x < env.finished_at - third]
    # With the GIL held while simulating, the counting thread would not run at all here.
    assert len(middle) >= 10, (len(middle), len(ticks), env.seconds)


CHILD = r"""
import json, sys
import perch
sweep = perch.load_sweep(sys.argv[1])
started = []
def progress(p):
    if p.done > 0 and not started:
        started.append(p.done)
        print("started", flush=True)
try:
    env = perch.run(sweep, threads=2, progress=progress, progress_interval=0.02)
    print(json.dumps({"interrupted": False}))
except KeyboardInterrupt as e:
    cells = e.envelope.cells
    e.envelope.save(sys.argv[2])
    print(json.dumps({"interrupted": True, "is_keyboard": type(e) is KeyboardInterrupt,
                      "complete": e.envelope.complete, "done": e.envelope.trajectories,
                      "total": sweep.cells * sweep.samples_per_cell,
                      "n_sum": int(cells["n"].sum())}), flush=True)
if len(sys.argv) > 3:
    started.clear()
    perch.run(sweep, threads=2, progress=progress, progress_interval=0.02)  # not caught: a plain Ctrl-C ending
"""


def _start_child(tmp_path, *extra):
    sweep = tmp_path / "big.yaml"
    sweep.write_text(small_sweep_text("big", samples=20000, vn_count=12, vt_count=4))
    env = dict(os.environ)
    return subprocess.Popen([sys.executable, "-c", CHILD, str(sweep), str(tmp_path / "out"),
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


def test_sigint_stops_a_run_cleanly_with_the_partial_envelope(tmp_path):
    child = _start_child(tmp_path)
    try:
        assert child.stdout.readline().strip() == "started"
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=120)
    finally:
        child.kill()
    assert child.returncode == 0, err
    r = json.loads(out.strip().splitlines()[-1])
    assert r["interrupted"] and r["is_keyboard"] and not r["complete"]
    assert 0 < r["done"] < r["total"]
    assert r["n_sum"] == r["done"]  # every trajectory run is in the partial envelope
    written = json.loads((tmp_path / "out" / "envelope.json").read_text())
    assert written["provenance"]["complete"] is False


def test_uncaught_ctrl_c_ends_python_like_keyboard_interrupt(tmp_path):
    child = _start_child(tmp_path, "again")
    try:
        assert child.stdout.readline().strip() == "started"
        child.send_signal(signal.SIGINT)
        assert json.loads(child.stdout.readline())["interrupted"]
        assert child.stdout.readline().strip() == "started"
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=120)
    finally:
        child.kill()
    # Python ends an uncaught KeyboardInterrupt by re-raising SIGINT on itself.
    assert child.returncode == -signal.SIGINT, (child.returncode, err)
    assert "KeyboardInterrupt: big: interrupted after" in err and "Traceback" in err

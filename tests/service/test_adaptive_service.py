"""Adaptive sweeps on the service (issue 12), real processes on loopback, a reduced grid.

`identical`: a sweep with an `adaptive:` block submitted to a coordinator gives, through
`perch envelope ID`, the envelope.csv and envelope.json of `perch run` byte for byte, with
1, 2 and 3 workers and with jobs cut another way (a coordinator restarted with
--cells-per-job 1 --samples-per-job 3); every run decides the same rounds (the requests
stored in adaptive_rounds are the same bytes); `perch status` and `perch watch` show the
rounds, points still open and the trajectories used.

`restarts`: the coordinator is killed with SIGKILL between two rounds (the next round decided
and stored, none of its results in) and inside a round (some of its results stored, not all),
and restarted on the same database each time; the sweep goes on with the same rounds and
ends with `perch run`'s envelope byte for byte, having decided the same rounds as an
uninterrupted sweep. (Jobs of one point x 10 samples that take the worker at least 50 ms
each, --test-job-delay-ms, so the test sees each state before it changes.)
"""

import json
import os
import re
import signal
import sys
import time

from harness import check, identical, main

SWEEP = """extends: $SRC/client/examples/vertical-wall.yaml
name: adaptive-service
normal_velocity: {min: 0.2, max: 3.6, count: 12}
tangential_velocity: {min: 0.0, max: 1.0, count: 4}
adaptive: {min_samples: 10, max_samples: 60, depth: 1}
"""


def rounds_of(c, sid):
    return c.db_query("SELECT round, requests FROM adaptive_rounds WHERE sweep_id = ? ORDER BY round",
                      sid)


def same_files(a, b, what):
    for f in ("envelope.csv", "envelope.json"):
        check(identical(f"{a}/{f}", f"{b}/{f}"), f"{what}: {f} differs from perch run's")


def test_identical(c):
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    j = json.load(open(f"{emb}/envelope.json"))
    print(f"ok   perch run: {j['adaptive']['rounds']} rounds, {j['adaptive']['trajectories']} "
          f"trajectories, {j['adaptive']['refined_points']} refined points")
    check(j["adaptive"]["rounds"] >= 4 and j["adaptive"]["refined_points"] > 0,
          "the reduced sweep should take several rounds and refine")
    c.start_coordinator()
    reference = None
    for n in (1, 2, 3):
        c.start_worker(f"w{n}")
        c.wait_workers(n)
        sid = c.submit(sweep)
        w = c.watch(sid)
        check(w.returncode == 0 and "complete" in w.stdout, f"watch: {w.returncode} {w.stdout}{w.stderr}")
        check("points open" in w.stderr and "round " in w.stderr, f"watch shows no rounds: {w.stderr!r}")
        dist = c.envelope(sid, os.path.join(c.tmp, f"dist{n}"))
        same_files(dist, emb, f"{n} workers")
        rounds = rounds_of(c, sid)
        check(len(rounds) == j["adaptive"]["rounds"],
              f"{len(rounds)} rounds stored, perch run made {j['adaptive']['rounds']}")
        if reference is None:
            reference = rounds
        check(rounds == reference, f"{n} workers decided other rounds than 1 worker")
        print(f"ok   {n} worker(s): envelope.csv and .json identical to perch run, "
              f"{len(rounds)} rounds stored")
    r = c.perch("status", sid)
    check(f"round {len(reference)}: 0 of" in r.stdout and "points open" in r.stdout,
          f"status of a complete adaptive sweep: {r.stdout}")
    print(f"ok   perch status: {r.stdout.splitlines()[-1].strip()}")

    # Jobs cut otherwise (1 point x 3 samples): the same rounds and envelope.
    c.coordinator.stop()
    c.start_coordinator(args=("--cells-per-job", "1", "--samples-per-job", "3"),
                        name="coordinator-small-jobs")
    c.wait_workers(3)
    sid = c.submit(sweep)
    w = c.watch(sid)
    check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist-small-jobs"))
    same_files(dist, emb, "jobs of 1 point x 3 samples")
    check(rounds_of(c, sid) == reference, "other rounds with other job sizes")
    jobs = c.db_query("SELECT MAX(cell_end - cell_begin), MAX(sample_end - sample_begin) FROM jobs "
                      "WHERE sweep_id = ?", sid)[0]
    check(jobs == (1, 3), f"job sizes {jobs}")
    print("ok   jobs of 1 point x 3 samples: the same rounds and files")

    # Bad adaptive settings are refused by perch submit with the field named, exit 2.
    bad = c.write_sweep("bad.yaml", SWEEP.replace("depth: 1", "depth: 1, levels: [1.5]"))
    r = c.perch("submit", bad, check_rc=False)
    check(r.returncode == 2 and "adaptive.levels" in r.stderr, f"bad levels: {r.returncode} {r.stderr}")
    print("ok   bad adaptive settings refused, exit 2")


def test_restarts(c):
    sweep = c.write_sweep("sweep.yaml", SWEEP)
    emb = c.run_embedded(sweep, os.path.join(c.tmp, "emb"))
    jobs_args = ("--cells-per-job", "1", "--samples-per-job", "10")
    c.start_coordinator(args=jobs_args, name="coordinator-1")
    worker = c.start_worker("w1", threads=2, args=("--test-job-delay-ms", "50"))
    c.wait_workers(1)
    sid = c.submit(sweep)

    def state():
        rounds = c.db_query("SELECT round, jobs FROM adaptive_rounds WHERE sweep_id = ? ORDER BY round",
                            sid)
        done = c.db_query("SELECT COUNT(*) FROM jobs WHERE sweep_id = ? AND done = 1", sid)[0][0]
        before = sum(jobs for _, jobs in rounds[:-1])
        return (rounds[-1][0] if rounds else 0), done - before, (rounds[-1][1] if rounds else 0)

    def restart(k, what):
        c.coordinator.kill()
        c.coordinator.popen.wait()
        r, done, jobs = state()
        c.start_coordinator(args=jobs_args, name=f"coordinator-{k}")
        print(f"ok   killed {what} (round {r}: {done} of its {jobs} jobs stored), restarted")
        return r, done, jobs

    # Between rounds: round 2 decided and stored, none of its results in yet.
    c.wait_until("round 2 decided", lambda: state()[0] >= 2 and state()[1] == 0, 60, 0.01)
    r, done, jobs = restart(2, "between rounds")
    check(r >= 2 and done == 0, f"not between rounds: round {r}, {done} of {jobs} jobs")
    # Inside a round: some of a later round's results stored, not all.
    c.wait_until("inside a later round", lambda: state()[0] > r and 0 < state()[1] < state()[2],
                 60, 0.01)
    # The worker paused there: perch status shows the round's progress so far.
    worker.kill(signal.SIGSTOP)
    time.sleep(0.3)
    st = c.perch("status", sid).stdout
    m = re.search(r"round (\d+): (\d+) of (\d+) points open, ([\d,]+) trajectories, .* \(this round ([\d,]+)/([\d,]+)\)", st)
    check(m, f"status inside a round: {st}")
    got, want = (int(m.group(i).replace(",", "")) for i in (5, 6))
    check(0 < got < want, f"status inside a round: {got}/{want} trajectories")
    print(f"ok   perch status inside a round: {m.group(0)}")
    r2, done, jobs = restart(3, "inside a round")
    worker.kill(signal.SIGCONT)
    check(r2 > r and 0 < done < jobs, f"not inside a round: round {r2}, {done} of {jobs} jobs")
    w = c.watch(sid)
    check(w.returncode == 0, f"watch: {w.returncode} {w.stderr}")
    dist = c.envelope(sid, os.path.join(c.tmp, "dist"))
    same_files(dist, emb, "after two coordinator kills")
    epochs = c.db_query("SELECT COUNT(DISTINCT epoch) FROM results WHERE sweep_id = ?", sid)[0][0]
    check(epochs == 3, f"results from {epochs} epochs, expected 3")
    # The same rounds as a sweep that was never interrupted.
    sid2 = c.submit(sweep)
    check(c.watch(sid2).returncode == 0, "second sweep")
    check(rounds_of(c, sid) == rounds_of(c, sid2), "the interrupted sweep decided other rounds")
    print(f"ok   envelope identical to perch run, {len(rounds_of(c, sid))} rounds as uninterrupted")


CASES = {"identical": (test_identical, 53), "restarts": (test_restarts, 54)}

if __name__ == "__main__":
    case = sys.argv[1]
    fn, domain = CASES[case]
    main(fn, f"adaptive-{case}", domain)

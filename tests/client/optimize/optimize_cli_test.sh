#!/usr/bin/env bash
# `perch optimize` end to end with real runs of the model: bad specs refused with file:line
# and exit 2 before any work; identical results for 1 and 2 threads; design.yaml accepted by
# `perch run --model` and giving the optimiser's own envelope; at least as good as a
# brute-force scan made with `perch run`; Ctrl-C (a real SIGINT) stops cleanly with the best
# design so far written. Runs are tiny (a 7 x 3 grid, few samples, few evaluations).
# Usage: optimize_cli_test.sh PATH/TO/perch SOURCE_DIR
set -u
perch=$1
src=$2
. "$(dirname "$0")/../cli_testlib.sh"

cat >"$tmp/sweep.yaml" <<YAML
extends: $src/client/examples/vertical-wall.yaml
name: small
samples_per_cell: 4
normal_velocity: {min: 0.4, max: 3.4, count: 7}
tangential_velocity: {min: 0.0, max: 1.0, count: 3}
YAML

# --- bad specs: file:line, exit 2, nothing written --------------------------------------------
bad() {  # name, expected text (grep -E), spec body
  printf '%s\n' "$3" >"$tmp/$1.yaml"
  "$perch" optimize "$tmp/$1.yaml" --out "$tmp/out-$1" --quiet >/dev/null 2>"$tmp/err"
  rc=$?
  if [ "$rc" = 2 ] && grep -qE "$2" "$tmp/err" && [ ! -e "$tmp/out-$1" ]; then
    ok "bad spec $1: exit 2, $(head -1 "$tmp/err" | cut -c1-110)"
  else
    fail "bad spec $1 (rc $rc)"; cat "$tmp/err"
  fi
}
head='extends: sweep.yaml
objective: {kind: success_area}'
bad unknown-parameter "unknown-parameter.yaml:4:[0-9]+: design\[0\]\.parameter: .*normal_dampign" "$head
design:
  - {parameter: foam.normal_dampign, lower: 0, upper: 8}"
bad empty-bounds "empty-bounds.yaml:4:[0-9]+: design\[0\]: the bounds are empty" "$head
design:
  - {parameter: foam.normal_damping, lower: 3, upper: 3}"
bad inverted-bounds "inverted-bounds.yaml:5:[0-9]+: design\[1\]: the bounds are inverted" "$head
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 8}
  - {parameter: rebound.stiffness, lower: 300, upper: 10}"
bad outside-range "outside-range.yaml:4:[0-9]+: design\[0\]: bounds must lie in .*physical range" "$head
design:
  - {parameter: foam.normal_damping, lower: -1, upper: 8}"
bad infeasible-vn "infeasible-vn.yaml:6:[0-9]+: constraints\[0\]: infeasible: min_perch_normal_velocity" "$head
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 8}
constraints:
  - {figure: min_perch_normal_velocity, max: 0.2}"
bad infeasible-minmax "infeasible-minmax.yaml:6:[0-9]+: constraints\[0\]: infeasible: .*min 5.* > max 2" "$head
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 8}
constraints:
  - {figure: mean_peak_rebound_force, min: 5, max: 2}"
bad infeasible-area "infeasible-area.yaml:6:[0-9]+: constraints\[0\]: infeasible: success_area" "$head
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 8}
constraints:
  - {figure: success_area, min: 1000}"
bad unknown-key "unknown-key.yaml:3:[0-9]+: .*desing" "$head
desing:
  - {parameter: foam.normal_damping, lower: 0, upper: 8}"
bad reference-outside "reference-outside.yaml:6:[0-9]+: references\[0\]\.set\[0\]: .*outside the bounds" "$head
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 3}
references:
  - {name: x, set: [foam.normal_damping=4.2]}"
bad two-at-once "\(2 errors\)" "$head
design:
  - {parameter: foam.normal_dampign, lower: 0, upper: 8}
  - {parameter: rebound.stiffness, lower: 300, upper: 10}"

# --- one study, 1 and 2 threads: identical files --------------------------------------------
cat >"$tmp/spec.yaml" <<YAML
name: tiny
extends: sweep.yaml
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 8}
  - {parameter: rebound.stiffness, lower: 10, upper: 300}
objective:
  kind: expected_success
  approach: {normal_velocity_mean: 2.4, normal_velocity_sd: 0.5, tangential_velocity_sd: 0.4, pitch_sd: 5, samples: 60}
second_objective: {kind: success_area}
constraints:
  - {figure: min_perch_normal_velocity, max: 1.5}
budget: {evaluations: 12, fresh_seeds: 3, sensitivity_trajectories: 1, pareto_levels: 2, pareto_evaluations: 4}
references:
  - {name: 2x normal damping, set: [foam.normal_damping=4.2]}
YAML
"$perch" optimize "$tmp/spec.yaml" --out "$tmp/t1" --threads 1 --quiet >"$tmp/t1.out" 2>&1
rc1=$?
"$perch" optimize "$tmp/spec.yaml" --out "$tmp/t2" --threads 2 --quiet >/dev/null 2>&1
rc2=$?
if [ "$rc1" = 0 ] && [ "$rc2" = 0 ]; then ok "optimize runs (exit 0)"; else fail "optimize rc $rc1 / $rc2"; cat "$tmp/t1.out"; fi
same=1
# design.yaml's header names its directory; the values must agree.
cmp -s <(grep -v '^#' "$tmp/t1/design.yaml") <(grep -v '^#' "$tmp/t2/design.yaml") ||
  { same=0; fail "design.yaml differs between 1 and 2 threads"; }
for f in history.csv optimize.json pareto.csv envelope/envelope.csv base/envelope.csv compare/compare.json; do
  cmp -s "$tmp/t1/$f" "$tmp/t2/$f" || { same=0; fail "$f differs between 1 and 2 threads"; }
done
[ "$same" = 1 ] && ok "1 and 2 threads: identical history, design, optimize.json, Pareto front, envelopes"
python3 - "$tmp/t1" <<'PY' && ok "outputs: report sections, history rows, fresh-draw interval, Morris rows" || fail "outputs"
import csv, json, os, sys
d = sys.argv[1]
j = json.load(open(d + "/optimize.json"))
rows = list(csv.DictReader(open(d + "/history.csv")))
assert len(rows) == j["evaluations"], len(rows)
search = [r for r in rows if not r["phase"].startswith("pareto")]
assert 2 <= len(search) <= 12 and len(rows) > len(search), (len(search), len(rows))
best = max((r for r in rows if r["feasible"] == "1"), key=lambda r: float(r["objective"]))
assert float(best["objective"]) == j["best"]["objective"]
assert j["best"]["objective"] >= j["base"]["objective"]  # the base is the search's first point
g = j["fresh"]["gain"]
assert g["lo95"] <= g["mean"] <= g["hi95"]
assert j["fresh"]["gain_confirmed"] == (g["lo95"] > 0)
assert [s["parameter"] for s in j["sensitivity"]] == ["foam.normal_damping", "rebound.stiffness"]
assert all(s["effects"] == 1 for s in j["sensitivity"])
report = open(d + "/report.md").read()
for section in ["## On fresh draws", "## Search history", "Morris elementary effects",
                "## Pareto front", "## Envelope of the optimum vs the base"]:
    assert section in report, section
for f in ["history.png", "history.svg", "pareto.png", "pareto.csv", "compare/compare.png",
          "envelope/envelope.png"]:
    assert os.path.getsize(os.path.join(d, f)) > 0, f
front = list(csv.DictReader(open(d + "/pareto.csv")))
assert front, "empty front"
for a in front:  # no front point dominates another
    for b in front:
        assert not (float(b["objective"]) > float(a["objective"]) and
                    float(b["second_objective"]) > float(a["second_objective"]))
PY

# --- a robust objective: a lower quantile over parameter draws --------------------------------
cat >"$tmp/robust.yaml" <<YAML
name: robust
extends: sweep.yaml
design:
  - {parameter: rebound.stiffness, lower: 10, upper: 300}
objective:
  kind: expected_success
  approach: {normal_velocity_mean: 2.4, normal_velocity_sd: 0.5, samples: 40}
  robust: {quantile: 0.25, draws: 4}
second_objective:
  kind: expected_success
  approach: {normal_velocity_mean: 2.4, normal_velocity_sd: 0.5, samples: 40}
budget: {evaluations: 3, fresh_seeds: 2, sensitivity_trajectories: 0}
YAML
"$perch" optimize "$tmp/robust.yaml" --out "$tmp/robust" --threads 2 --quiet >/dev/null 2>"$tmp/err" || { fail "robust run"; cat "$tmp/err"; }
python3 - "$tmp/robust" <<'PY' && ok "robust objective: the 0.25 quantile over 4 parameter draws lies below the plain mean" || fail "robust"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1] + "/history.csv")))
assert rows
for r in rows:  # lower quantile of per-draw values vs P(success) over all draws together
    assert float(r["objective"]) <= float(r["second_objective"]) + 0.05, r
assert any(float(r["objective"]) < float(r["second_objective"]) for r in rows), rows
PY

# --- design.yaml is a model overlay perch run --model takes: the optimiser's envelope --------
if "$perch" run "$tmp/sweep.yaml" --model "$tmp/t1/design.yaml" --out "$tmp/run" --quiet >/dev/null 2>"$tmp/err" &&
   cmp -s "$tmp/run/envelope.csv" "$tmp/t1/envelope/envelope.csv"; then
  ok "perch run --model design.yaml: the optimiser's envelope, byte for byte"
else
  fail "perch run --model design.yaml"; cat "$tmp/err"
fi
"$perch" simulate --vn 1.4 --model "$tmp/t1/design.yaml" >/dev/null 2>"$tmp/err" &&
  ok "perch simulate --model design.yaml" || { fail "simulate --model"; cat "$tmp/err"; }

# --- at least as good as a brute-force scan made by perch run -------------------------------
# success_area over rebound.stiffness (no uncertainty on it): the scan's best value, from
# perch run's own envelopes, is a floor the search must reach (same draws: the sweep's seed).
cat >"$tmp/scan.yaml" <<YAML
name: scan
extends: sweep.yaml
design:
  - {parameter: rebound.stiffness, lower: 10, upper: 300}
objective: {kind: success_area}
budget: {evaluations: 14, fresh_seeds: 2, sensitivity_trajectories: 0}
YAML
"$perch" optimize "$tmp/scan.yaml" --out "$tmp/scan" --threads 2 --quiet >/dev/null 2>&1 || fail "scan optimize"
for k in 10 30 60 100 150 220 300; do
  printf 'rebound:\n  stiffness: %s\n' "$k" >"$tmp/k$k.yaml"
  "$perch" run "$tmp/sweep.yaml" --model "$tmp/k$k.yaml" --out "$tmp/k$k" --threads 2 --quiet >/dev/null 2>&1
  "$perch" envelope "$tmp/k$k" --json >"$tmp/k$k.json"
done
python3 - "$tmp" <<'PY' && ok "the search reaches the best of a 7-point perch run scan" || fail "scan"
import json, sys
t = sys.argv[1]
scan = {k: sum(p["success_area"] for p in json.load(open(f"{t}/k{k}.json")))
        for k in [10, 30, 60, 100, 150, 220, 300]}
j = json.load(open(t + "/scan/optimize.json"))
print("scan", scan, "search", j["best"]["objective"], j["best"]["design"])
assert j["best"]["objective"] >= max(scan.values()) - 1e-9, (j["best"], scan)
# The base (150 N/m) scored by the optimiser equals perch run's envelope of it.
assert abs(j["base"]["objective"] - scan[150]) < 1e-9, (j["base"], scan[150])
PY

# --- Ctrl-C: a real SIGINT stops cleanly with the best design so far ------------------------
cat >"$tmp/long.yaml" <<YAML
name: long
extends: sweep.yaml
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 8}
  - {parameter: rebound.stiffness, lower: 10, upper: 300}
objective:
  kind: expected_success
  approach: {normal_velocity_mean: 2.4, normal_velocity_sd: 0.5, tangential_velocity_sd: 0.4, pitch_sd: 5, samples: 3000}
budget: {evaluations: 500}
YAML
"$perch" optimize "$tmp/long.yaml" --out "$tmp/int" --threads 2 >"$tmp/int.out" 2>"$tmp/int.err" &
pid=$!
for _ in $(seq 1 600); do
  [ -f "$tmp/int/history.csv" ] && [ "$(wc -l <"$tmp/int/history.csv")" -ge 4 ] && break
  sleep 0.1
done
kill -INT "$pid"
wait "$pid"
rc=$?
python3 - "$tmp/int" <<'PY' && [ "$rc" = 130 ] && ok "SIGINT: exit 130, best design so far in design.yaml, report marked" || { fail "SIGINT (rc $rc)"; tail -3 "$tmp/int.err"; }
import csv, glob, json, sys
import yaml
d = sys.argv[1]
rows = list(csv.DictReader(open(d + "/history.csv")))
j = json.load(open(d + "/optimize.json"))
assert j["interrupted"] is True and 3 <= len(rows) < 500, (j["interrupted"], len(rows))
best = max(rows, key=lambda r: float(r["objective"]))
design = yaml.safe_load(open(d + "/design.yaml"))
assert design["foam"]["normal_damping"] == float(best["foam.normal_damping"])
assert design["rebound"]["stiffness"] == float(best["rebound.stiffness"])
assert "**Interrupted**" in open(d + "/report.md").read()
assert not glob.glob(d + "/*.tmp") and not glob.glob(d + "/*.part")
PY

# --- --resume: an interrupted study continues to the uninterrupted run's files ------------------
cat >"$tmp/res.yaml" <<YAML
name: resumable
extends: sweep.yaml
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 8}
  - {parameter: rebound.stiffness, lower: 10, upper: 300}
objective:
  kind: expected_success
  approach: {normal_velocity_mean: 2.4, normal_velocity_sd: 0.5, tangential_velocity_sd: 0.4, pitch_sd: 5, samples: 2000}
second_objective: {kind: success_area}
budget: {evaluations: 16, fresh_seeds: 2, sensitivity_trajectories: 1, pareto_levels: 1, pareto_evaluations: 8}
YAML
"$perch" optimize "$tmp/res.yaml" --out "$tmp/res-ref" --threads 2 --quiet >/dev/null 2>&1 || fail "resume reference run"
"$perch" optimize "$tmp/res.yaml" --out "$tmp/res" --threads 2 --quiet >"$tmp/res.out" 2>&1 &
pid=$!
for _ in $(seq 1 600); do
  [ -f "$tmp/res/history.csv" ] && [ "$(wc -l <"$tmp/res/history.csv")" -ge 6 ] && break
  sleep 0.05
done
kill -INT "$pid"; wait "$pid"; rc=$?
rows=$(($(wc -l <"$tmp/res/history.csv") - 1))
if [ "$rc" = 130 ] && [ -s "$tmp/res/.perch-optimize/evaluations.jsonl" ] \
   && grep -q "continue with: perch optimize --resume $tmp/res" "$tmp/res.out"; then
  ok "SIGINT after $rows evaluations: exit 130, journal kept, the command to continue printed"
else
  fail "interrupt before resume (rc $rc)"; cat "$tmp/res.out"
fi
# A changed spec is refused, naming it; nothing written.
sed 's/upper: 300/upper: 299/' "$tmp/res.yaml" >"$tmp/res-changed.yaml"
before=$(cd "$tmp/res" && find . -type f | sort | xargs md5sum)
"$perch" optimize --resume "$tmp/res" "$tmp/res-changed.yaml" --quiet >/dev/null 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "res-changed.yaml (or the sweep it extends) is not the study interrupted there" "$tmp/err" \
  && [ "$(cd "$tmp/res" && find . -type f | sort | xargs md5sum)" = "$before" ] \
  && ok "--resume with a changed spec: exit 2, named, nothing written" || { fail "--resume changed spec (rc $rc)"; cat "$tmp/err"; }
# Resumed on one thread: the files of the uninterrupted two-thread run.
"$perch" optimize --resume "$tmp/res" --threads 1 --quiet >"$tmp/res2.out" 2>&1; rc=$?
same=1
cmp -s <(grep -v '^#' "$tmp/res/design.yaml") <(grep -v '^#' "$tmp/res-ref/design.yaml") || { same=0; echo "differs: design.yaml"; }
for f in history.csv optimize.json pareto.csv envelope/envelope.csv base/envelope.csv compare/compare.json; do
  cmp -s "$tmp/res/$f" "$tmp/res-ref/$f" || { same=0; echo "differs: $f"; }
done
[ "$rc" = 0 ] && [ "$same" = 1 ] && [ ! -e "$tmp/res/.perch-optimize" ] \
  && ok "--resume: history, design, optimize.json, Pareto front and envelopes identical to the uninterrupted run" \
  || { fail "resume (rc $rc)"; cat "$tmp/res2.out"; }
"$perch" optimize --resume "$tmp/res" >"$tmp/res3.out" 2>&1 && grep -q "complete, nothing to resume" "$tmp/res3.out" \
  && ok "--resume of a complete study: nothing to do, exit 0" || { fail "resume complete"; cat "$tmp/res3.out"; }
python3 - "$tmp/res-ref" <<'PY' && ok "Pareto front from an epsilon-constraint scan of its own: its searches' rows in history.csv, found_by/scan_optimum in pareto.csv" || fail "pareto scan rows"
import csv, sys
d = sys.argv[1]
rows = list(csv.DictReader(open(d + "/history.csv")))
phases = {r["phase"] for r in rows}
assert "pareto anchor" in phases, phases  # the search for the second objective's optimum B
report = open(d + "/report.md").read()
assert "epsilon-constraint scan" in report
# A level between A and B is searched whenever B beats A on the second objective.
if "| B |" in report:
    assert "pareto level 1" in phases, phases
front = list(csv.DictReader(open(d + "/pareto.csv")))
assert front and {"found_by", "scan_optimum"} <= set(front[0]), front[:1]
PY

finish optimize_cli_test

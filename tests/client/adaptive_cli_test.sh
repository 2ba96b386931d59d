#!/usr/bin/env bash
# `perch run` of adaptive sweeps end to end (client/envelope/ADAPTIVE.md), real process and
# files: byte-identical envelopes for 1 and 2 threads, and after Ctrl-C or SIGKILL and --resume; grid points drawn exactly as a uniform
# sweep's (seed, cell, sample); valid intervals and verdicts; refined rows with their depth;
# the budget held; --adaptive defaults; bad `adaptive:` blocks refused with file:line.
# Usage: adaptive_cli_test.sh PATH/TO/perch SOURCE_DIR
set -u
perch=$1
src=$2
. "$(dirname "$0")/cli_testlib.sh"

# A small copy of the main job's sweep (same model, uncertainty and scatter).
cat >"$tmp/small.yaml" <<YAML
extends: $src/client/examples/vertical-wall.yaml
name: small
samples_per_cell: 8
normal_velocity: {min: 0.2, max: 3.6, count: 9}
tangential_velocity: {min: 0.0, max: 1.0, count: 3}
YAML
cat >"$tmp/adaptive.yaml" <<YAML
extends: $tmp/small.yaml
name: small-adaptive
adaptive:
  levels: [0.5, 0.9]
  min_samples: 8
  max_samples: 60
  depth: 2
YAML

# --- byte-identical for any threads ----------------------------------------------------
"$perch" run "$tmp/adaptive.yaml" --out "$tmp/a1" --threads 1 --quiet >"$tmp/a1.txt" || fail "adaptive run, 1 thread"
"$perch" run "$tmp/adaptive.yaml" --out "$tmp/a2" --threads 2 --quiet >/dev/null || fail "adaptive run, 2 threads"
for f in envelope.csv envelope.json envelope.svg envelope.csv-metadata.json; do
  if cmp -s "$tmp/a1/$f" "$tmp/a2/$f"; then ok "identical $f with 1 and 2 threads"; else fail "$f differs between 1 and 2 threads"; fi
done

# --- a uniform run of the same grid with min_samples per cell --------------------------
"$perch" run "$tmp/small.yaml" --out "$tmp/u" --threads 2 --quiet >/dev/null || fail "uniform run"

/usr/bin/python3 - "$tmp/a1" "$tmp/u" <<'PY' && ok "adaptive envelope: intervals, verdicts, depth, draws" || fail "adaptive envelope contents"
import csv, json, math, sys
betaln = lambda a, b: math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b)
a, u = sys.argv[1], sys.argv[2]
rows = list(csv.DictReader(open(a + "/envelope.csv")))
meta = json.load(open(a + "/envelope.csv-metadata.json"))
assert meta["dc:conformsTo"] == "perch.envelope-adaptive.csv.v1", meta["dc:conformsTo"]
names = [c["name"] for c in meta["tableSchema"]["columns"]]
assert names == list(rows[0].keys()), "metadata columns differ from the header"
env = json.load(open(a + "/envelope.json"))
ad = env["adaptive"]
assert ad["levels"] == [0.5, 0.9] and ad["confidence"] == 0.95, ad
grid = [r for r in rows if r["depth"] == "0"]
refined = [r for r in rows if r["depth"] != "0"]
assert len(grid) == 27, len(grid)
assert refined, "no refined points"
assert {r["depth"] for r in refined} <= {"1", "2"}
assert sum(int(r["n"]) for r in rows) == ad["trajectories"]
alpha = 0.05
for r in rows:
    n, k = int(r["n"]), int(r["k"])
    assert 8 <= n <= 60, n
    assert r["wilson_lo"] == "" and r["jeffreys_lo"] == "", "Wilson/Jeffreys written for an adaptive sweep"
    lo, hi = float(r["interval_lo"]), float(r["interval_hi"])
    # The reported interval lies inside the mixture sequence at the final (k, n),
    # recomputed here from its definition: log M_n(p) < log(1/alpha).
    def logm(p):
        return betaln(1 + k, 1 + n - k) - (k * math.log(p) if k else 0) - ((n - k) * math.log1p(-p) if n > k else 0)
    # (The ends are printed to 6 decimals: test 1e-6 inside them.)
    for p in (lo + 1e-6, hi - 1e-6):
        if 1e-9 < p < 1 - 1e-9:
            assert logm(p) <= math.log(1 / alpha), (r["cell"], p, logm(p))
    for level in ("0.5", "0.9"):
        v = r["verdict_" + level]
        L = float(level)
        assert v == ("above" if lo > L else "below" if hi < L else "open"), (r["cell"], v, lo, hi)
    decided = all(r["verdict_" + l] != "open" for l in ("0.5", "0.9"))
    assert r["stop"] == ("decided" if decided else "max_samples"), (r["stop"], decided, n)
# Grid points are drawn as the uniform sweep draws (seed, cell, sample): every point
# stopped at its first look (8 samples) has the uniform run's counts.
urows = {r["cell"]: r for r in csv.DictReader(open(u + "/envelope.csv"))}
checked = 0
outcomes = ["success", "no_latch", "jam", "pad_failure", "slip", "solver_error"]
for r in grid:
    if r["n"] == "8":
        assert [r[o] for o in outcomes] == [urows[r["cell"]][o] for o in outcomes], r["cell"]
        checked += 1
assert checked >= 5, checked
# Refined points lie between grid points at 1/2^depth of the spacing.
vn = sorted({float(r["normal_velocity_m_s"]) for r in grid})
h = vn[1] - vn[0]
for r in refined:
    x = (float(r["normal_velocity_m_s"]) - vn[0]) / h * 2 ** int(r["depth"])
    assert abs(x - round(x)) < 1e-6, r
# The boundary polylines: every crossing inside its band, bands inside the segment.
b = ad["boundaries"]
assert any(line["points"] for e in b for line in e["polylines"]), "no boundary"
for e in b:
    for line in e["polylines"]:
        for p in line["points"]:
            x = p["normal_velocity"] if line["along"] == "normal_velocity" else p["tangential_velocity"]
            assert p["band"][0] <= x + 1e-12 <= p["band"][1] + 2e-12, p
PY

# --- the budget -------------------------------------------------------------------------
cat >"$tmp/budget.yaml" <<YAML
extends: $tmp/adaptive.yaml
name: small-budget
adaptive: {levels: [0.5], min_samples: 8, max_samples: 60, budget: 500, depth: 2}
YAML
"$perch" run "$tmp/budget.yaml" --out "$tmp/b" --threads 2 --quiet >/dev/null || fail "budget run"
/usr/bin/python3 - "$tmp/b" <<'PY' && ok "budget of 500 held" || fail "budget not held"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1] + "/envelope.csv")))
total = sum(int(r["n"]) for r in rows)
assert 216 <= total <= 500, total
assert any(r["stop"] == "budget" for r in rows), "nothing stopped by the budget"
PY

# --- --adaptive on a plain sweep: the defaults -----------------------------------------
"$perch" run "$tmp/small.yaml" --adaptive --out "$tmp/d" --threads 2 --quiet >/dev/null || fail "--adaptive run"
/usr/bin/python3 - "$tmp/d" <<'PY' && ok "--adaptive uses the defaults" || fail "--adaptive defaults"
import csv, json, sys
env = json.load(open(sys.argv[1] + "/envelope.json"))
ad = env["adaptive"]
assert ad["levels"] == [0.5] and ad["confidence"] == 0.95 and ad["depth"] == 2 and ad["budget"] == 0, ad
rows = list(csv.DictReader(open(sys.argv[1] + "/envelope.csv")))
assert min(int(r["n"]) for r in rows) == 10 and max(int(r["n"]) for r in rows) <= 1000
PY

# --- Ctrl-C and SIGKILL: the rounds done are kept; --resume ends as an uninterrupted run ---
vwa="$src/client/examples/vertical-wall-adaptive.yaml"
"$perch" run "$vwa" --out "$tmp/full" --threads 2 --samples-csv --quiet >/dev/null || fail "uninterrupted adaptive run"
wait_state() {  # DIR PID: until DIR/.perch-run/state.json holds 2 saved rounds (or PID ends)
  for _ in $(seq 1 600); do
    /usr/bin/python3 -c 'import json,sys; sys.exit(0 if len(json.load(open(sys.argv[1]))["adaptive_rounds"]) >= 2 else 1)' \
      "$1/.perch-run/state.json" 2>/dev/null && return 0
    kill -0 "$2" 2>/dev/null || return 1
    sleep 0.02
  done
  return 1
}
"$perch" run "$vwa" --out "$tmp/int" --threads 1 --checkpoint-interval 0.01 --quiet >/dev/null &
pid=$!
wait_state "$tmp/int" $pid || fail "no checkpoint of an adaptive run"
kill -INT $pid
wait $pid; code=$?
/usr/bin/python3 - "$tmp/int" "$code" <<'PY' && ok "interrupted adaptive run: exit 130, partial envelope" || fail "interrupted adaptive run (exit $code)"
import json, sys
assert sys.argv[2] == "130", sys.argv[2]
env = json.load(open(sys.argv[1] + "/envelope.json"))
assert env["provenance"]["complete"] is False
points = env["cells"] + env["adaptive"]["refined"]
assert any(c["stop"] == "running" for c in points), "nothing left running"
PY
"$perch" run --resume "$tmp/int" --threads 2 --quiet >/dev/null || fail "--resume of an interrupted adaptive run"
for f in envelope.csv envelope.json; do
  cmp -s "$tmp/int/$f" "$tmp/full/$f" && ok "Ctrl-C, --resume: $f as uninterrupted" || fail "Ctrl-C, --resume: $f differs"
done
[ ! -e "$tmp/int/.perch-run" ] && ok "state removed once complete" || fail ".perch-run left after completion"
"$perch" run "$vwa" --out "$tmp/kill" --threads 1 --samples-csv --checkpoint-interval 0.01 --quiet >/dev/null &
pid=$!
wait_state "$tmp/kill" $pid || fail "no checkpoint of an adaptive run (samples)"
sleep 0.3
kill -KILL $pid
wait $pid 2>/dev/null; code=$?
[ "$code" = 137 ] && [ -e "$tmp/kill/.perch-run/state.json" ] && [ -e "$tmp/kill/samples.csv.part" ] &&
  ok "adaptive run killed mid-way with its rounds saved" || fail "not killed mid-way (exit $code)"
"$perch" run --resume "$tmp/kill" --threads 2 --quiet >/dev/null || fail "--resume of a killed adaptive run"
for f in envelope.csv envelope.json samples.csv; do
  cmp -s "$tmp/kill/$f" "$tmp/full/$f" && ok "SIGKILL, --resume: $f as uninterrupted" || fail "SIGKILL, --resume: $f differs"
done

# --- bad adaptive blocks: file:line, exit 2, nothing written ---------------------------
bad() {  # NAME YAML-BLOCK EXPECTED-TEXT
  printf 'extends: %s\nname: bad\n%s\n' "$tmp/small.yaml" "$2" >"$tmp/$1.yaml"
  out=$("$perch" run "$tmp/$1.yaml" --out "$tmp/bad-$1" --quiet 2>&1); code=$?
  if [ "$code" = 2 ] && echo "$out" | grep -q "$1.yaml:[0-9]*:[0-9]*: .*$3" && [ ! -e "$tmp/bad-$1/envelope.csv" ]; then
    ok "refused: $1"
  else
    fail "$1: exit $code: $out"
  fi
}
bad level 'adaptive: {levels: [0.5, 1.0]}' "adaptive.levels\[1\].*strictly between 0 and 1"
bad twice 'adaptive: {levels: [0.5, 0.5]}' "given twice"
bad minmax 'adaptive:
  min_samples: 50
  max_samples: 10' "adaptive.max_samples: min_samples (50) exceeds max_samples (10)"
bad confidence 'adaptive: {confidence: 1.5}' "confidence"
bad unknown 'adaptive: {levls: [0.5]}' "levls"
bad depth 'adaptive: {depth: 12}' "depth"

# --- --samples-csv: every trajectory of every round, the same bytes for any threads ------
"$perch" run "$tmp/adaptive.yaml" --samples-csv --out "$tmp/sc1" --threads 1 --quiet >/dev/null || fail "--samples-csv, 1 thread"
"$perch" run "$tmp/adaptive.yaml" --samples-csv --out "$tmp/sc2" --threads 2 --quiet >/dev/null || fail "--samples-csv, 2 threads"
cmp -s "$tmp/sc1/samples.csv" "$tmp/sc2/samples.csv" && ok "adaptive samples.csv identical with 1 and 2 threads" || fail "adaptive samples.csv differs between threads"
cmp -s "$tmp/sc1/envelope.csv" "$tmp/a1/envelope.csv" && ok "--samples-csv leaves envelope.csv as it was" || fail "envelope.csv changed with --samples-csv"
/usr/bin/python3 - "$tmp/sc1" <<'PY' && ok "adaptive samples.csv: one row per trajectory, counts and coordinates of envelope.csv" || fail "adaptive samples.csv contents"
import csv, collections, sys
d = sys.argv[1]
env = {r["cell"]: r for r in csv.DictReader(open(d + "/envelope.csv"))}
rows = list(csv.DictReader(open(d + "/samples.csv")))
assert len(rows) == sum(int(r["n"]) for r in env.values()), (len(rows), "rows")
by = collections.defaultdict(list)
for r in rows:
    by[r["cell"]].append(r)
assert set(by) == set(env), "points differ"
refined = 0
for cell, rs in by.items():
    e = env[cell]
    assert sorted(int(r["sample"]) for r in rs) == list(range(int(e["n"]))), cell
    assert sum(r["outcome"] == "success" for r in rs) == int(e["k"]), cell
    assert all(abs(float(r["cell_normal_velocity_m_s"]) - float(e["normal_velocity_m_s"])) < 1e-6 and
               abs(float(r["cell_tangential_velocity_m_s"]) - float(e["tangential_velocity_m_s"])) < 1e-6
               for r in rs), cell
    refined += e["depth"] != "0"
assert refined > 0, "no refined point in samples.csv"
PY

finish adaptive_cli_test

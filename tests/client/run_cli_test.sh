#!/usr/bin/env bash
# `perch run`, `perch envelope`, `perch compare` end to end, on real files and a real
# process: byte-identical envelopes for any threads and job size, tidy CSV, per-sample rows,
# measured overlays, bad input refused before any work, Ctrl-C keeps what is done, and the
# Fig. 11 design directions on the written outputs.
# Usage: run_cli_test.sh PATH/TO/perch SOURCE_DIR
set -u
perch=$1
src=$2
. "$(dirname "$0")/cli_testlib.sh"
# pandas is Debian's python3-pandas (deploy/setup.sh), so Debian's python reads the files.

# A smaller copy of the main job's sweep (same model, uncertainty and scatter).
cat >"$tmp/small.yaml" <<YAML
extends: $src/client/examples/vertical-wall.yaml
name: small
samples_per_cell: 8
normal_velocity: {min: 0.2, max: 3.6, count: 18}
tangential_velocity: {min: 0.0, max: 1.0, count: 6}
YAML

# --- byte-identical envelope.csv: 1 and 2 threads, three job sizes ---------------------
"$perch" run "$tmp/small.yaml" --out "$tmp/ref" --threads 1 --quiet >/dev/null || fail "reference run"
for args in "--threads 2" "--threads 2 --cells-per-job 5 --samples-per-job 3" \
            "--threads 1 --cells-per-job 13 --samples-per-job 1" "--threads 2 --cells-per-job 40"; do
  "$perch" run "$tmp/small.yaml" --out "$tmp/run" $args --quiet >/dev/null || fail "run $args"
  if cmp -s "$tmp/ref/envelope.csv" "$tmp/run/envelope.csv" && cmp -s "$tmp/ref/envelope.json" "$tmp/run/envelope.json"; then
    ok "identical envelope with $args"
  else
    fail "envelope differs with $args"; diff "$tmp/ref/envelope.csv" "$tmp/run/envelope.csv" | head -5
  fi
done

# --- the outputs ------------------------------------------------------------------------
/usr/bin/python3 - "$tmp/ref" <<'PY' || fail "outputs"
import csv, json, sys
d = sys.argv[1]
import pandas
lines = open(d + "/envelope.csv").read().splitlines()
assert not any(l.startswith("#") for l in lines), "comment lines in envelope.csv"
assert not any(f.lower() == "nan" for r in csv.reader(lines) for f in r), "nan in envelope.csv"
assert len({len(r) for r in csv.reader(lines)}) == 1, "rows of different lengths"
rows = list(csv.DictReader(open(d + "/envelope.csv")))
assert len(rows) == 18 * 6, len(rows)
# pandas with no options: every column, one row per cell, the cell column 0..N-1
df = pandas.read_csv(d + "/envelope.csv")
assert df.shape == (108, len(rows[0])), df.shape
assert list(df["cell"]) == list(range(108))
assert df["n"].sum() == 108 * 8 and (df["k"] <= df["n"]).all()
assert df["mean_latch_time_s"].isna().any() and df["mean_latch_time_s"].notna().any()  # empty = missing
for col in ["cell", "configuration", "normal_velocity_m_s", "tangential_velocity_m_s", "n", "k",
            "success", "no_latch", "jam", "pad_failure", "slip", "solver_error", "p_hat",
            "wilson_lo", "wilson_hi", "jeffreys_lo", "jeffreys_hi", "dominant_failure",
            "uncertain_boundary", "mean_peak_rebound_force_n", "mean_limit_margin"]:
    assert col in rows[0], col
for r in rows:
    n = int(r["n"]); assert n == 8
    assert sum(int(r[o]) for o in ["success","no_latch","jam","pad_failure","slip","solver_error"]) == n
    assert float(r["wilson_lo"]) <= float(r["p_hat"]) <= float(r["wilson_hi"])
meta = json.load(open(d + "/envelope.csv-metadata.json"))
assert meta["url"] == "envelope.csv" and meta["dc:conformsTo"] == "perch.envelope.csv.v2"
assert [c["name"] for c in meta["tableSchema"]["columns"]] == list(rows[0].keys())
units = {c["name"]: c.get("perch:unit") for c in meta["tableSchema"]["columns"]}
assert units["normal_velocity_m_s"] == "m/s" and units["mean_peak_rebound_force_n"] == "N"
pv = meta["perch:provenance"]
assert pv["seed"] == 2014 and pv["complete"] is True and pv["model_hash"] and pv["git_commit"]
assert pv["sundials"] and pv["solver"].startswith("ERK_DP")
j = json.load(open(d + "/envelope.json"))
assert j["provenance"]["complete"] is True and len(j["cells"]) == 108
assert j["sweep"]["configurations"][0]["resolved_model"]["body"]["mass"] == 0.12
assert open(d + "/envelope.png", "rb").read(8) == b"\x89PNG\r\n\x1a\n"
assert b"<svg" in open(d + "/envelope.svg", "rb").read(4096)
PY
[ "$fails" = 0 ] && ok "csv/json/svg/png outputs"

"$perch" envelope "$tmp/ref" >"$tmp/summary.txt" || fail "perch envelope"
grep -qE "^vertical \(90 deg, pitch 0 deg\) +108 +[0-9]+ +[0-9]+ +[0-9.]+  0.00: v_n [0-9.]+-[0-9.]+ +no_latch [0-9]+" "$tmp/summary.txt" \
  && grep -q "uncertain: 95% interval contains 0.5" "$tmp/summary.txt" \
  && ok "envelope summary: a table row per panel" || { fail "summary"; cat "$tmp/summary.txt"; }
# A single-point sweep shows its answer: k/n and the interval.
printf 'extends: %s/client/examples/microspine-trial.yaml\nsamples_per_cell: 200\n' "$src" >"$tmp/spine.yaml"
"$perch" run "$tmp/spine.yaml" --out "$tmp/spine" --quiet >/dev/null && "$perch" envelope "$tmp/spine" >"$tmp/spine.txt"
grep -qE "^  v_n 1.50, v_t 0.20 m/s: [0-9]+/200 perch = [01]\.[0-9]{3} \(95% Wilson 0\.[0-9]{3}-[01]\.[0-9]{3}\)" "$tmp/spine.txt" \
  && ! grep -q "n/a" "$tmp/spine.txt" && ok "single-point summary: k/n with interval" || { fail "single-point summary"; cat "$tmp/spine.txt"; }

# --- progress: a bar on a terminal, log lines otherwise ------------------------------------
"$perch" run "$tmp/small.yaml" --out "$tmp/p" 2>"$tmp/plain.err" >/dev/null
grep -q "^progress: 864/864 traj, .*/s, ETA 0:00; success" "$tmp/plain.err" && ! grep -q $'\r' "$tmp/plain.err" \
  && ok "log lines without a terminal" || { fail "plain progress"; cat "$tmp/plain.err"; }
script -qec "$perch run $tmp/small.yaml --out $tmp/p" /dev/null >"$tmp/tty.out" 2>&1
grep -q $'\r.*\[########################\] 100% 864/864 traj' "$tmp/tty.out" \
  && ok "progress bar on a terminal" || { fail "tty progress"; cat -v "$tmp/tty.out" | head -5; }

# --- per-sample rows, deterministic --------------------------------------------------------
"$perch" run "$tmp/small.yaml" --out "$tmp/s1" --threads 1 --samples-csv --quiet >/dev/null
"$perch" run "$tmp/small.yaml" --out "$tmp/s2" --threads 2 --samples-csv --cells-per-job 7 --quiet >/dev/null
rows=$(($(wc -l <"$tmp/s1/samples.csv") - 1))
[ "$rows" = $((108 * 8)) ] && cmp -s "$tmp/s1/samples.csv" "$tmp/s2/samples.csv" \
  && ok "samples.csv: $rows rows, identical for 1 and 2 threads" || fail "samples.csv ($rows rows)"

# --- measured overlay ---------------------------------------------------------------------
cat >"$tmp/trials.csv" <<CSV
trial,configuration,normal_velocity_m_s,tangential_velocity_m_s,outcome
1,vertical,1.4,0.3,success
2,vertical,1.4,0.3,success
3,vertical,2.8,0.3,pad_failure
CSV
"$perch" run "$tmp/small.yaml" --out "$tmp/m" --measured "$tmp/trials.csv" --quiet >/dev/null \
  && [ -s "$tmp/m/envelope.png" ] && ok "measured overlay" || fail "measured overlay"
printf 'trial,configuration,normal_velocity_m_s,tangential_velocity_m_s,outcome\n1,vertical,-1,0,success\n2,vertical,1,0,bounced\n' >"$tmp/bad-trials.csv"
"$perch" run "$tmp/small.yaml" --out "$tmp/never" --measured "$tmp/bad-trials.csv" --quiet 2>"$tmp/err"
rc=$?
if [ "$rc" = 2 ] && grep -q "bad-trials.csv:2:.*normal_velocity_m_s '-1'" "$tmp/err" && grep -q "bad-trials.csv:3:.*outcome 'bounced'" "$tmp/err" && [ ! -e "$tmp/never" ]; then
  ok "bad trials refused before any work"
else
  fail "bad trials (rc $rc)"; cat "$tmp/err"
fi

# --- bad sweep: exit 2, file:line, nothing written ------------------------------------------
printf 'samples_per_cell: 4\nnormal_velocity: {min: 0.5, max: 2, count: 4}\nuncertainty:\n  - {parameter: foam.normal_damping, kind: uniform, lower: 3, upper: 1}\n' >"$tmp/bad.yaml"
"$perch" run "$tmp/bad.yaml" --out "$tmp/never" 2>"$tmp/err"
rc=$?
if [ "$rc" = 2 ] && grep -q "bad.yaml:4:5: uncertainty\[0\]: a uniform distribution needs lower < upper" "$tmp/err" && [ ! -e "$tmp/never" ]; then
  ok "bad sweep refused with file:line"
else
  fail "bad sweep (rc $rc)"; cat "$tmp/err"
fi

# A file with several mistakes gets them all in one go, each at its file:line:col with the fix.
cat >"$tmp/many.yaml" <<'YAML'
samples_per_cell: 0
normal_velocity: {min: 2, max: 0.5, count: 4}
pitch: {min: 0, max: 10, count: 1}
tangential_velocty: [0]
configurations: [vertical, moon]
uncertainty:
  - {parameter: foam.normal_damping, kind: uniform, lower: 3, upper: 1}
  - {parameter: foam.dampng, kind: normal, mean: 1, sd: 0.1}
  - {parameter: foam.stiffness, kind: normal, mean: 100, sd: abc}
YAML
"$perch" run "$tmp/many.yaml" --out "$tmp/never" 2>"$tmp/err"; rc=$?
expect_all=1
for want in "many.yaml:1:19: samples_per_cell = 0 is outside its physical range" \
            "many.yaml:2:18: normal_velocity: min must not exceed max" \
            "many.yaml:3:8: pitch: configuration 'vertical' fixes the pitch" \
            "many.yaml:3:33: pitch.count: count 1 takes one value" \
            "many.yaml:4:1: unknown key 'tangential_velocty'; did you mean 'tangential_velocity'" \
            "many.yaml:5:28: configurations\[1\]: unknown configuration 'moon'" \
            "many.yaml:7:5: uncertainty\[0\]: a uniform distribution needs lower < upper" \
            "many.yaml:8:17: uncertainty\[1\].parameter: unknown parameter 'foam.dampng'" \
            "many.yaml:9:62: uncertainty\[2\].sd = 'abc' is not a finite number" "(9 errors)"; do
  grep -q -- "$want" "$tmp/err" || { expect_all=0; echo "missing: $want"; }
done
[ "$rc" = 2 ] && [ "$expect_all" = 1 ] && [ ! -e "$tmp/never" ] \
  && [ "$(grep -c '^samples_per_cell\|many.yaml:1:' "$tmp/err")" = 1 ] \
  && [ "$(grep -o 'many.yaml:[0-9]*' "$tmp/err" | sort -t: -k2 -n -c 2>&1)" = "" ] \
  && ok "a sweep's 9 mistakes reported together, in file order, each at file:line:col, exit 2" || { fail "many errors (rc $rc)"; cat "$tmp/err"; }

# --- Ctrl-C: stops cleanly, keeps what is done ------------------------------------------------
cat >"$tmp/big.yaml" <<YAML
extends: $src/client/examples/vertical-wall.yaml
name: big
samples_per_cell: 2000
YAML
"$perch" run "$tmp/big.yaml" --out "$tmp/int" --threads 2 >"$tmp/int.out" 2>"$tmp/int.err" &
pid=$!
sleep 2
kill -INT "$pid"
wait "$pid"
rc=$?
python3 - "$tmp/int" <<'PY' && [ "$rc" = 130 ] && ok "SIGINT: exit 130, partial envelope kept" || { fail "SIGINT (rc $rc)"; tail -3 "$tmp/int.err"; }
import json, sys
j = json.load(open(sys.argv[1] + "/envelope.json"))
done = sum(c["n"] for c in j["cells"])
assert j["provenance"]["complete"] is False, "marked complete"
assert 0 < done < 756 * 2000, done
assert all(sum(c["counts"].values()) == c["n"] for c in j["cells"])
PY

# --- memory stays bounded: 10x the samples, same footprint ---------------------------------
# Cheap trajectories (the truss jams at touchdown) so 10^6 of them take seconds.
for n in 100 1000; do
  cat >"$tmp/mem$n.yaml" <<YAML
name: mem
seed: 1
samples_per_cell: $n
normal_velocity: {values: [0.3]}
tangential_velocity: {min: 1.0, max: 1.2, count: 1000}
scatter: {normal_velocity: 0.01}
YAML
  /usr/bin/time -f "%M" -o "$tmp/rss$n" "$perch" run "$tmp/mem$n.yaml" --out "$tmp/mem$n" --quiet >/dev/null || fail "memory run $n"
done
rss100=$(tail -1 "$tmp/rss100"); rss1000=$(tail -1 "$tmp/rss1000")
if [ $((rss1000 - rss100)) -lt 8000 ]; then
  ok "memory bounded: 10^5 trajectories ${rss100} kB, 10^6 ${rss1000} kB max RSS"
else
  fail "memory grows: ${rss100} kB -> ${rss1000} kB"
fi

# --- Fig. 11 directions on the outputs ------------------------------------------------------
for variant in fig11-2x-normal-damping fig11-4x-tangential-damping fig11-soft-rebound-no-foam-damping; do
  cat >"$tmp/$variant.yaml" <<YAML
extends: $src/client/examples/$variant.yaml
samples_per_cell: 8
normal_velocity: {min: 0.2, max: 3.6, count: 18}
tangential_velocity: {min: 0.0, max: 1.0, count: 6}
YAML
  "$perch" run "$tmp/$variant.yaml" --out "$tmp/$variant" --quiet >/dev/null || fail "run $variant"
  "$perch" compare "$tmp/ref" "$tmp/$variant" --out "$tmp/cmp-$variant" >/dev/null || fail "compare $variant"
done
python3 - "$tmp" <<'PY' && ok "Fig. 11 directions" || fail "Fig. 11 directions"
import json, sys
d = sys.argv[1]
def panel(v): return json.load(open(f"{d}/cmp-{v}/compare.json"))["panels"][0]
for v in ["fig11-2x-normal-damping", "fig11-4x-tangential-damping", "fig11-soft-rebound-no-foam-damping"]:
    p = panel(v)
    # Every design enlarges the expected perching area; 4x tangential damping only
    # slightly in this model (ASSUMPTIONS.md, "Fig. 11"), so cells are only required not to
    # be lost on balance there.
    assert p["new_success_area"] > p["base_success_area"], v
    assert p["cells_gained"] >= p["cells_lost"], v
    if v != "fig11-4x-tangential-damping":
        assert p["cells_gained"] > p["cells_lost"], v
soft = panel("fig11-soft-rebound-no-foam-damping")
assert soft["new_min_perch_vn"] < soft["base_min_perch_vn"]
two = panel("fig11-2x-normal-damping")
assert two["new_max_perch_vn"] > two["base_max_perch_vn"]
# compare.json lists the points gained and lost; checked against the two envelope.csv files.
import csv
def perching(path):
    return {(round(float(r["normal_velocity_m_s"]), 6), round(float(r["tangential_velocity_m_s"]), 6)): float(r["p_hat"]) >= 0.5
            for r in csv.DictReader(open(path))}
for v in ["fig11-2x-normal-damping", "fig11-soft-rebound-no-foam-damping"]:
    j = json.load(open(f"{d}/cmp-{v}/compare.json"))
    assert j["format"] == "perch.compare.v2"
    p = j["panels"][0]
    before, after = perching(f"{d}/ref/envelope.csv"), perching(f"{d}/{v}/envelope.csv")
    gained = {k for k in after if after[k] and not before[k]}
    lost = {k for k in after if before[k] and not after[k]}
    key = lambda q: (round(q["normal_velocity_m_s"], 6), round(q["tangential_velocity_m_s"], 6))
    assert {key(q) for q in p["gained"]} == gained and len(p["gained"]) == p["cells_gained"] > 0, v
    assert {key(q) for q in p["lost"]} == lost and len(p["lost"]) == p["cells_lost"], v
    assert all(q["new_p_hat"] >= 0.5 > q["base_p_hat"] for q in p["gained"]), v
    assert all(q["base_p_hat"] >= 0.5 > q["new_p_hat"] for q in p["lost"]), v
PY
for v in fig11-2x-normal-damping; do [ -s "$tmp/cmp-$v/compare.png" ] || fail "compare.png"; done

# --- a path that is not a directory is said at once, not taken for a sweep id ------------
PERCH_DDS_DOMAIN=231 "$perch" envelope "$tmp/nonexistent-dir" >"$tmp/nodir.out" 2>&1
rc=$?
if [ $rc = 2 ] && grep -q "nonexistent-dir: not a directory" "$tmp/nodir.out" &&
   ! grep -qi "coordinator\|no sweep" "$tmp/nodir.out"; then
  ok "perch envelope of a missing directory: exit 2, said at once"
else
  fail "perch envelope of a missing directory: exit $rc"; cat "$tmp/nodir.out"
fi

finish "run cli"

#!/usr/bin/env bash
# What `perch run` leaves on disk, as a user meets it: samples.csv with the drawn values
# (checked against the sweep's distributions and by re-simulating rows with `perch
# simulate`), --out refusing a directory that holds something else, atomic writes,
# Ctrl-C + --resume ending byte-identical to an uninterrupted run, and the --samples-csv
# rename with its deprecated alias.
# Usage: run_outputs_cli_test.sh PATH/TO/perch SOURCE_DIR
set -u
perch=$1
src=$2
. "$(dirname "$0")/cli_testlib.sh"
# pandas is Debian's python3-pandas (deploy/setup.sh), so Debian's python reads the files.

cat >"$tmp/small.yaml" <<YAML
extends: $src/client/examples/vertical-wall.yaml
name: small
samples_per_cell: 30
normal_velocity: {min: 0.2, max: 3.6, count: 18}
tangential_velocity: {min: 0.0, max: 1.0, count: 6}
YAML

# --- samples.csv: commanded values, scatter applied, every drawn parameter -----------------
"$perch" run "$tmp/small.yaml" --out "$tmp/s" --samples-csv --quiet >/dev/null || fail "run --samples-csv"
/usr/bin/python3 - "$tmp/s" <<'PY' && ok "samples.csv: draws follow the sweep's distributions; pandas reads it" || fail "samples.csv draws"
import csv, math, statistics, sys, pandas
d = sys.argv[1]
assert not any(f.lower() == "nan" for r in csv.reader(open(d + "/samples.csv")) for f in r), "nan in samples.csv"
rows = list(csv.DictReader(open(d + "/samples.csv")))
assert len(rows) == 108 * 30
for col in ["cell", "sample", "cell_normal_velocity_m_s", "cell_tangential_velocity_m_s", "cell_pitch_deg",
            "scatter_normal_velocity_m_s", "scatter_tangential_velocity_m_s", "scatter_pitch_deg",
            "wall.normal_damping", "foam.normal_damping", "gripper.truss.stroke", "body.inertia", "outcome"]:
    assert col in rows[0], col
df = pandas.read_csv(d + "/samples.csv")
assert df.shape[0] == len(rows) and df["latch_time_s"].isna().any()  # empty figures read as missing
env = pandas.read_csv(d + "/envelope.csv")
joined = df.merge(env[["cell", "normal_velocity_m_s"]], on="cell", suffixes=("", "_env"))
assert (abs(joined["cell_normal_velocity_m_s"] - joined["normal_velocity_m_s_env"]) < 1e-6).all()
f = lambda c: [float(r[c]) for r in rows]
n = len(rows)
def near(values, mean, sd, what):
    m = statistics.fmean(values)
    assert abs(m - mean) < 4 * sd / math.sqrt(n), (what, m, mean)
# the schema's sweep: scatter sd 0.05 m/s, 0.05 m/s, 2 deg about the cell values
for c, sd in [("scatter_tangential_velocity_m_s", 0.05), ("scatter_pitch_deg", 2.0)]:
    near(f(c), 0.0, sd, c)
    assert abs(statistics.pstdev(f(c)) - sd) < 0.05 * sd, (c, statistics.pstdev(f(c)))
for r in rows:
    assert abs(float(r["pitch_deg"]) - float(r["cell_pitch_deg"]) - float(r["scatter_pitch_deg"])) < 2e-4
w = f("wall.normal_damping"); assert 18 <= min(w) and max(w) <= 40
inertia = f("body.inertia"); assert 2e-4 <= min(inertia) and max(inertia) <= 3e-4
near(inertia, 2.5e-4, 1e-4 / math.sqrt(12), "inertia")
med = statistics.median(f("foam.normal_damping")); assert abs(math.log(med / 2.1)) < 0.02, med
near(f("gripper.truss.stroke"), 0.01065, 0.0005, "stroke")
# a draw per trajectory, not per cell
assert len({r["wall.normal_damping"] for r in rows[:30]}) == 30
PY
# The logged draws are what the trajectory used: `perch simulate` with them gives the same result.
python3 - "$tmp/s/samples.csv" >"$tmp/resim.txt" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
for i in [5, 700, 1500, 2222, 3100]:
    r = rows[i]
    sets = " ".join(f"--set {p}={r[p]}" for p in ["wall.normal_damping", "foam.normal_damping", "gripper.truss.stroke", "body.inertia"])
    print(r["outcome"], r["latch_time_s"] or "-", f"--vn {r['normal_velocity_m_s']} --vt {r['tangential_velocity_m_s']} --pitch {r['pitch_deg']} {sets}")
PY
resim_ok=1
while read -r outcome latch args; do
  # shellcheck disable=SC2086
  j=$("$perch" simulate $args --json) || { resim_ok=0; break; }
  python3 -c "
import json, sys
j = json.loads(sys.argv[1]); lt = j['figures']['latch_time_s']
assert j['outcome'] == sys.argv[2], (j['outcome'], sys.argv[2])
assert (sys.argv[3] == '-' and lt is None) or abs(lt - float(sys.argv[3])) < 1e-4 * max(1, abs(lt)), (lt, sys.argv[3])
" "$j" "$outcome" "$latch" || { resim_ok=0; echo "row: $outcome $latch $args"; }
done <"$tmp/resim.txt"
[ "$resim_ok" = 1 ] && [ -s "$tmp/resim.txt" ] && ok "samples.csv rows re-simulated with perch simulate: same outcome and latch time" \
  || fail "re-simulation differs"

# --- the --samples-csv rename: --samples still works, says it is deprecated --------------------
"$perch" run "$tmp/small.yaml" --out "$tmp/old" --samples --quiet >/dev/null 2>"$tmp/err" \
  && grep -q "warning: --samples is deprecated .* use --samples-csv" "$tmp/err" && cmp -s "$tmp/s/samples.csv" "$tmp/old/samples.csv" \
  && ok "--samples: deprecated alias, same samples.csv, warns" || { fail "--samples alias"; cat "$tmp/err"; }
"$perch" run --help | grep -q -- "--samples-csv" && ! "$perch" run --help | grep -qE -- "--samples( |$)" \
  && ok "--help lists --samples-csv, not the old spelling" || fail "--help"

# --- --out: refuse what is not an earlier output of this sweep ----------------------------------
mkdir -p "$tmp/mine" && echo "my notes" >"$tmp/mine/notes.txt"
"$perch" run "$tmp/small.yaml" --out "$tmp/mine" --quiet >/dev/null 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "already holds 1 file that is not a perch envelope (notes.txt); nothing was written.*--force" "$tmp/err" \
  && [ "$(ls "$tmp/mine")" = notes.txt ] && ok "--out with other files: refused, exit 2, untouched" || { fail "--out refusal (rc $rc)"; cat "$tmp/err"; }
printf 'extends: %s\nname: other\n' "$tmp/small.yaml" >"$tmp/other.yaml"
cp -r "$tmp/s" "$tmp/s-copy"
"$perch" run "$tmp/other.yaml" --out "$tmp/s" --quiet >/dev/null 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "already holds the envelope of another sweep, 'small'" "$tmp/err" && diff -r -q "$tmp/s" "$tmp/s-copy" >/dev/null \
  && ok "--out with another sweep's envelope: refused" || { fail "other sweep (rc $rc)"; cat "$tmp/err"; }
"$perch" run "$tmp/small.yaml" --out "$tmp/s" --set foam.stiffness=90 --quiet >/dev/null 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "sweep 'small' run with different settings" "$tmp/err" \
  && ok "--out with the same sweep under other settings: refused" || { fail "changed settings (rc $rc)"; cat "$tmp/err"; }
"$perch" run "$tmp/small.yaml" --out "$tmp/s" --quiet >/dev/null 2>"$tmp/err" \
  && cmp -s "$tmp/s/envelope.csv" "$tmp/s-copy/envelope.csv" && [ ! -e "$tmp/s/samples.csv" ] \
  && ok "--out with an earlier output of the same sweep: rerun in place (stale samples.csv removed)" || { fail "same sweep rerun"; cat "$tmp/err"; }
"$perch" run "$tmp/other.yaml" --out "$tmp/mine" --force --quiet >/dev/null \
  && [ -s "$tmp/mine/envelope.csv" ] && ok "--force overwrites" || fail "--force"
leftovers=$(find "$tmp" -name '*.tmp' -o -name '*.part')
[ -z "$leftovers" ] && ok "atomic writes leave no .tmp/.part files" || fail "left over: $leftovers"

# --- Ctrl-C, then --resume: byte-identical to an uninterrupted run ------------------------------
cat >"$tmp/long.yaml" <<YAML
extends: $src/client/examples/vertical-wall.yaml
name: long
samples_per_cell: 1200
normal_velocity: {min: 0.2, max: 3.6, count: 18}
tangential_velocity: {min: 0.0, max: 1.0, count: 6}
YAML
"$perch" run "$tmp/long.yaml" --out "$tmp/ref" --threads 2 --samples-csv --cells-per-job 3 --quiet >/dev/null || fail "reference run"
"$perch" run "$tmp/long.yaml" --out "$tmp/int" --threads 2 --samples-csv --cells-per-job 3 --quiet >"$tmp/int.out" 2>&1 &
pid=$!
sleep 1.5
kill -INT "$pid"
wait "$pid"; rc=$?
if [ "$rc" = 130 ] && [ -s "$tmp/int/.perch-run/state.json" ] && grep -q "continue with: perch run --resume $tmp/int" "$tmp/int.out" \
   && ! cmp -s "$tmp/ref/samples.csv" "$tmp/int/samples.csv"; then
  ok "SIGINT: exit 130, resumable state kept, the command to continue printed"
else
  fail "interrupt (rc $rc; the run may have finished before the signal)"; cat "$tmp/int.out"
fi
# The interrupted run's files, to check that a refused resume leaves them as they are.
snapshot() { (cd "$tmp/int" && find . -type f | sort | xargs md5sum); }
before=$(snapshot)
"$perch" run --resume "$tmp/int" --set foam.stiffness=1 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "resume $tmp/int: --set foam.stiffness=1 changes the sweep interrupted there" "$tmp/err" \
  && grep -q "foam.stiffness: .* in the interrupted run, 1 now" "$tmp/err" && grep -q "nothing was written" "$tmp/err" \
  && [ "$(snapshot)" = "$before" ] \
  && ok "--resume --set of another value: refused naming the parameter and both values, nothing written" \
  || { fail "--resume --set (rc $rc)"; cat "$tmp/err"; }
sed 's/count: 6}/count: 5}/' "$tmp/long.yaml" >"$tmp/long5.yaml"
"$perch" run "$tmp/long5.yaml" --resume "$tmp/int" 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "the sweep file $tmp/long5.yaml is not the sweep interrupted there" "$tmp/err" \
  && grep -q "tangential_velocity.count: 6 in the interrupted run, 5 now" "$tmp/err" && [ "$(snapshot)" = "$before" ] \
  && ok "--resume with another sweep file: refused naming the field that differs, nothing written" \
  || { fail "--resume other sweep (rc $rc)"; cat "$tmp/err"; }
"$perch" run "$tmp/long.yaml" --resume "$tmp/int" --out "$tmp/x" 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "give only --threads or --quiet" "$tmp/err" && [ ! -e "$tmp/x" ] \
  && ok "--resume with --out: refused" || { fail "--resume --out (rc $rc)"; cat "$tmp/err"; }
# Resume on one thread (a different schedule), naming the same sweep file again (as a user
# repeating the interrupted command does), interrupt it again, resume again.
"$perch" run "$tmp/long.yaml" --resume "$tmp/int" --threads 1 --quiet >/dev/null 2>&1 &
pid=$!
sleep 1
kill -INT "$pid"; wait "$pid"; rc1=$?
"$perch" run --resume "$tmp/int" --quiet >"$tmp/res.out" 2>&1; rc=$?
same=1
for f in envelope.csv envelope.csv-metadata.json envelope.json samples.csv; do
  cmp -s "$tmp/ref/$f" "$tmp/int/$f" || { same=0; echo "differs: $f"; }
done
[ "$rc" = 0 ] && [ "$same" = 1 ] && [ ! -e "$tmp/int/.perch-run" ] \
  && ok "resumed twice (second interrupt rc $rc1): envelope and samples.csv byte-identical to an uninterrupted run" \
  || { fail "resume (rc $rc)"; cat "$tmp/res.out"; }
# Killed outright (SIGKILL: no handler runs): the periodic checkpoint is enough to resume.
"$perch" run "$tmp/long.yaml" --out "$tmp/kill" --threads 2 --samples-csv --cells-per-job 3 --quiet \
  --checkpoint-interval 0.2 >/dev/null 2>&1 &
pid=$!
sleep 2
kill -KILL "$pid"; wait "$pid" 2>/dev/null
if [ -s "$tmp/kill/.perch-run/state.json" ] && [ ! -e "$tmp/kill/envelope.json" ]; then
  "$perch" run --resume "$tmp/kill" --quiet >"$tmp/kill.out" 2>&1; rc=$?
  same=1
  for f in envelope.csv envelope.json samples.csv; do cmp -s "$tmp/ref/$f" "$tmp/kill/$f" || { same=0; echo "differs: $f"; }; done
  [ "$rc" = 0 ] && [ "$same" = 1 ] && ok "SIGKILL: resumed from the last checkpoint, byte-identical" \
    || { fail "resume after SIGKILL (rc $rc)"; cat "$tmp/kill.out"; }
else
  fail "SIGKILL: no checkpoint written (or the run finished within 2 s)"; ls -la "$tmp/kill" "$tmp/kill/.perch-run"
fi
# Starting afresh in a killed run's directory (only its checkpoint there) is allowed too.
"$perch" run "$tmp/long.yaml" --out "$tmp/kill2" --quiet --checkpoint-interval 0.2 >/dev/null 2>&1 &
pid=$!; sleep 1; kill -KILL "$pid"; wait "$pid" 2>/dev/null
[ -s "$tmp/kill2/.perch-run/sweep.binpb" ] && [ ! -e "$tmp/kill2/envelope.json" ] \
  && "$perch" run "$tmp/long.yaml" --out "$tmp/kill2" --threads 2 --cells-per-job 3 --quiet >/dev/null 2>"$tmp/err" \
  && cmp -s "$tmp/kill2/envelope.csv" "$tmp/ref/envelope.csv" && [ ! -e "$tmp/kill2/.perch-run" ] \
  && ok "fresh run over a killed run of the same sweep (no --force needed)" \
  || { fail "fresh run over a killed run"; cat "$tmp/err"; ls -a "$tmp/kill2"; }
"$perch" run --resume "$tmp/int" >"$tmp/again.out" 2>&1 && grep -q "already complete, nothing to resume" "$tmp/again.out" \
  && ok "--resume of a complete run: nothing to do, exit 0" || fail "resume complete"
mkdir -p "$tmp/empty"
"$perch" run --resume "$tmp/empty" 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "nothing to resume" "$tmp/err" && ok "--resume without state: exit 2" || { fail "resume nothing (rc $rc)"; cat "$tmp/err"; }

finish "run outputs cli"

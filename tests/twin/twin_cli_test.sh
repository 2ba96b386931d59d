#!/bin/bash
# perch-twin's command line against the real Perch binary: a campaign from the shipped design
# is written in TRIALS_FORMAT.md's CSV, is deterministic per seed, and `perch calibrate
# --score-only` reads and scores it; the options change what they say; bad input exits 2
# naming the problem.
#   twin_cli_test.sh PERCH_TWIN PERCH SOURCE_DIR
set -u
twin=$1 perch=$2 src=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
design=$src/client/examples/calibration-design.yaml

# --- a campaign: format, size, numbering, outcomes ---
"$twin" synth --design "$design" --seed 1 --out "$work/a.csv" 2>"$work/a.log" || fail "synth exit $?"
header=$(grep -v '^#' "$work/a.csv" | head -1)
[ "$header" = "trial,configuration,surface_angle_deg,pitch_deg,gripper,normal_velocity_m_s,tangential_velocity_m_s,outcome,trace" ] ||
  fail "header: $header"
rows=$(grep -v '^#' "$work/a.csv" | tail -n +2 | wc -l)
[ "$rows" -eq 1440 ] || fail "1440 rows expected, got $rows"
grep -v '^#' "$work/a.csv" | tail -n +2 | awk -F, -v bad=0 '$1 != NR || $9 != "" || NF != 9 {bad=1} END {exit bad}' ||
  fail "trials not numbered 1..N with an empty trace column"
for o in success no_latch jam pad_failure unknown_failure; do
  grep -q ",$o,\$" "$work/a.csv" || fail "no $o in the campaign"
done
grep -q "trials simulated" "$work/a.log" || fail "no summary on stderr"

# --- deterministic per seed, different across seeds ---
"$twin" synth --design "$design" --seed 1 --out "$work/b.csv" 2>/dev/null
cmp -s "$work/a.csv" "$work/b.csv" || fail "same seed, different campaign"
"$twin" synth --design "$design" --seed 2 --out "$work/c.csv" 2>/dev/null
cmp -s "$work/a.csv" "$work/c.csv" && fail "seeds 1 and 2 gave the same campaign"

# --- the real perch calibrate reads and scores it ---
"$perch" calibrate --measured "$work/a.csv" --out "$work/score" --score-only --no-envelopes --quiet \
  >"$work/score.log" 2>&1 || { cat "$work/score.log"; fail "perch calibrate --score-only failed"; }
python3 - "$work/score/calibration.json" <<'PY' || fail "calibration.json does not score 1440 trials"
import json, math, sys
d = json.load(open(sys.argv[1]))
assert d["mode"] == "score" and d["trials"] == 1440 and d["conditions"] == 72, d
assert math.isfinite(d["deviance"]) and d["deviance"] > 0, d
PY

# --- options ---
"$twin" synth --design "$design" --seed 1 --out "$work/m.csv" --modeless --trials 5 --missing 0.2 \
  --lapse 0 --effect pad_slip.max_travel=0.004 --scatter-scale 1.3 2>/dev/null || fail "options exit $?"
outcomes=$(grep -v '^#' "$work/m.csv" | tail -n +2 | cut -d, -f8 | sort -u | tr '\n' ' ')
[ "$outcomes" = "failure success " ] || fail "--modeless outcomes: $outcomes"
rows=$(grep -v '^#' "$work/m.csv" | tail -n +2 | wc -l)
{ [ "$rows" -gt 250 ] && [ "$rows" -lt 330 ]; } || fail "--trials 5 --missing 0.2: $rows rows of 360"
"$perch" calibrate --measured "$work/m.csv" --out "$work/score-m" --score-only --no-envelopes --quiet \
  >/dev/null 2>&1 || fail "perch calibrate cannot score a modeless campaign"
"$twin" synth --design "$design" --seed 1 --out "$work/s.csv" --trials 2 --effect pad_slip=0.004 2>/dev/null
grep -q ",slip,\$" "$work/s.csv" || fail "pad_slip hidden, no slip recorded"
"$twin" synth --design "$design" --seed 1 --out "$work/p.csv" --trials 2 --perturb 9 2>"$work/p.log"
grep -q "foam.stiffness x" "$work/p.log" || fail "--perturb does not print what it drew"

"$twin" synth --design "$design" --seed 1 --out "$work/v.csv" --trials 2 \
  --set twin.foam.stiffening=0 --set twin.foam.bottom_stiffness=0 2>/dev/null || fail "--set exit $?"
"$twin" synth --design "$design" --seed 1 --out "$work/v0.csv" --trials 2 2>/dev/null
cmp -s <(grep -v '^#' "$work/v.csv") <(grep -v '^#' "$work/v0.csv") && fail "--set changed nothing"

# --- simulate ---
json=$("$twin" simulate --surface vertical --vn 1.4 --vt 0.3 --json)
python3 -c 'import json,sys; d=json.loads(sys.argv[1]); assert d["outcome"]=="success" and d["latch_time_s"]>0 and d["peak_pad_load_n"]>0 and 0.15<d["restitution"]<0.35, d' "$json" ||
  fail "simulate --json: $json"
"$twin" simulate --surface inverted --vn 2.6 | grep -q "pad_failure" || fail "inverted 2.6 m/s should peel"

# --- bad input: exit 2 and a message naming the problem ---
expect_2() {  # expect_2 WHAT PATTERN CMD...
  local what=$1 pattern=$2
  shift 2
  "$@" >"$work/out" 2>&1
  local rc=$?
  [ $rc -eq 2 ] || fail "$what: exit $rc, expected 2"
  grep -q -- "$pattern" "$work/out" || fail "$what: message lacks '$pattern': $(cat "$work/out")"
}
expect_2 "unknown effect" "unknown effect" "$twin" synth --design "$design" --seed 1 --out "$work/x.csv" --effect pad_sleep=0.004
expect_2 "effect out of range" "must lie in" "$twin" synth --design "$design" --seed 1 --out "$work/x.csv" --effect limit_scale=3
printf 'name: bad\ntrials_per_condition: 5\nconfigurations:\n  - name: vertical\n    normal_velocity: {min: 0.5, max: 3.3, count: 8}\n    tangental_velocity: {values: [0]}\n' >"$work/bad.yaml"
expect_2 "misspelt design key" "bad.yaml:6" "$twin" synth --design "$work/bad.yaml" --seed 1 --out "$work/x.csv"
expect_2 "missing design" "cannot read" "$twin" synth --design "$work/none.yaml" --seed 1 --out "$work/x.csv"
expect_2 "bad surface" "--surface" "$twin" simulate --surface wall --vn 1.4
expect_2 "away from the surface" "--vn" "$twin" simulate --vn -1
expect_2 "unknown parameter" "unknown parameter" "$twin" simulate --vn 1.4 --set foam.stifness=90
expect_2 "unknown synth --set key" "unknown parameter" "$twin" synth --design "$design" --seed 1 --out "$work/x.csv" --set wall.dampning=3
[ -e "$work/x.csv" ] && fail "a refused campaign wrote its output"

if [ $fails -ne 0 ]; then
  echo "$fails failure(s)"
  exit 1
fi
echo "twin_cli_test: all passed"

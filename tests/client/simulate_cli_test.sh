#!/usr/bin/env bash
# `perch simulate` end to end: outputs, --json, --trace, and bad input -> exit 2 with a
# message that names the problem. Usage: simulate_cli_test.sh PATH/TO/perch
set -u
perch=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0
check() {  # check NAME EXPECTED_RC PATTERN -- command...
  local name=$1 want=$2 pattern=$3; shift 4
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  if [ "$rc" != "$want" ]; then
    echo "FAIL $name: exit $rc, want $want"; cat "$tmp/out" "$tmp/err"; fails=$((fails+1)); return
  fi
  if ! grep -qE -- "$pattern" "$tmp/out" "$tmp/err"; then
    echo "FAIL $name: output lacks /$pattern/"; cat "$tmp/out" "$tmp/err"; fails=$((fails+1)); return
  fi
  echo "ok   $name"
}

check perches 0 '^outcome: success' -- "$perch" simulate --vn 1.4 --vt 0.3
check pad_failure 0 '^outcome: pad_failure' -- "$perch" simulate --surface vertical --vn 2.8 --vt 0.3
check inverted 0 'surface 180.0 deg' -- "$perch" simulate --surface inverted --vn 1.2
check degrees 0 'surface 135.0 deg' -- "$perch" simulate --surface 135 --vn 1.2
check microspine 0 '"gripper": "microspine"' -- "$perch" simulate --gripper microspine --vn 1.5 --vt 0.2 --json
check json 0 '"outcome": "no_latch"' -- "$perch" simulate --vn 0.4 --json
python3 -c "import json,sys; j=json.load(open('$tmp/out')); assert j['outcome']=='no_latch' and 'figures' in j" \
  || { echo "FAIL json: not one JSON object"; fails=$((fails+1)); }
check set 0 '^outcome: success' -- "$perch" simulate --vn 2.8 --vt 0.3 --set wall.normal_damping=60
check version 0 'SUNDIALS 6.4.1' -- "$perch" --version

# --trace writes 1 kHz rows with the sensor columns.
check trace 0 '^outcome' -- "$perch" simulate --vn 1.4 --vt 0.3 --trace "$tmp/trace.csv"
if ! head -2 "$tmp/trace.csv" | grep -q 'sensor_normal,sensor_shear$'; then
  echo "FAIL trace: header"; fails=$((fails+1))
fi
rows=$(grep -c '^0\.0[0-9][0-9]000,' "$tmp/trace.csv")
[ "$rows" -ge 50 ] || { echo "FAIL trace: only $rows 1 kHz rows"; fails=$((fails+1)); }

# Bad input: exit 2 and a message naming the problem.
check away 2 'must point towards the surface' -- "$perch" simulate --vn -1
check nan 2 "^--vn: 'nan' is not a number; give normal touchdown velocity towards the surface, m/s" -- "$perch" simulate --vn nan
check nan_vt 2 "^--vt: 'nan' is not a number; give tangential touchdown velocity, m/s" -- "$perch" simulate --vn 1 --vt nan
# CLI11's bare "Could not convert" replaced by the option, what it is and its unit.
check vn_text 2 "^--vn: 'abc' is not a number; give normal touchdown velocity towards the surface, m/s" -- "$perch" simulate --vn abc
check pitch_text 2 "^--pitch: '5deg' is not a number; give body misalignment to the surface, deg" -- "$perch" simulate --vn 1 --pitch 5deg
check threads_text 2 "^--threads: '1.5' is not a whole number; give worker threads" -- "$perch" run x.yaml --out /nonexistent --threads 1.5
! grep -q "Could not convert" "$tmp/err" || { echo "FAIL: CLI11's message still shown"; fails=$((fails+1)); }
# A model file's errors all at once, each with its line.
printf 'foam:
  stifness: 90
  normal_damping: fast
body:
  mass: -1
' >"$tmp/bad-model.yaml"
check all_errors 2 "\(3 errors\)" -- "$perch" simulate --vn 1 --model "$tmp/bad-model.yaml"
grep -q "bad-model.yaml:2:3: unknown key 'stifness'" "$tmp/err" && grep -q "bad-model.yaml:3:19: foam.normal_damping = 'fast'" "$tmp/err" \
  && grep -q "bad-model.yaml:5:9: body.mass = -1 is outside" "$tmp/err" || { echo "FAIL all_errors: lines"; cat "$tmp/err"; fails=$((fails+1)); }
check mass 2 'body.mass = -0.1 is outside its physical range' -- "$perch" simulate --vn 1 --set body.mass=-0.1
check unknown_set 2 "unknown key 'stifness' in 'foam'; did you mean 'stiffness'" -- "$perch" simulate --vn 1 --set foam.stifness=3
check surface 2 "give vertical, inverted" -- "$perch" simulate --vn 1 --surface sideways
check gripper 2 "valid: dry-adhesive, microspine" -- "$perch" simulate --vn 1 --gripper velcro
printf 'foam:\n  normal_damping: 4.2\n  tangental_damping: 8\n' >"$tmp/model.yaml"
check model_file 2 "model.yaml:3:3: unknown key 'tangental_damping'" -- "$perch" simulate --vn 1 --model "$tmp/model.yaml"
check missing_file 2 "cannot open file" -- "$perch" simulate --vn 1 --model "$tmp/none.yaml"
check missing_vn 2 "vn is required" -- "$perch" simulate
printf 'foam:\n  normal_damping: 4.2\n' >"$tmp/good.yaml"
check model_ok 0 '^outcome' -- "$perch" simulate --vn 1.4 --model "$tmp/good.yaml"

[ "$fails" = 0 ] && echo "all passed" || { echo "$fails failed"; exit 1; }

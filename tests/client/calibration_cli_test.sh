#!/usr/bin/env bash
# `perch effects`, `perch synth`, `perch calibrate` end to end on real files: the library's
# JSON shape, bad input refused with the line or field named (exit 2, nothing written), a
# small calibration that names a hidden latch bounce and writes every promised file, the
# written model.yaml usable by other commands, and results that do not depend on threads.
# Usage: calibration_cli_test.sh PATH/TO/perch SOURCE_DIR
set -u
perch=$1
src=$2
. "$(dirname "$0")/cli_testlib.sh"

# --- perch effects ---------------------------------------------------------------------
"$perch" effects --json >"$tmp/effects.json" || fail "effects --json"
python3 - "$tmp/effects.json" <<'PY' && ok "effects --json: at least 8 effects with name, changes_outcomes, signature, parameters{name,unit,range,typical}" || fail "effects --json shape"
import json, sys
j = json.load(open(sys.argv[1]))
e = j["effects"]
assert len(e) >= 8, len(e)
names = [x["name"] for x in e]
assert len(set(names)) == len(names)
for x in e:
    assert isinstance(x["changes_outcomes"], bool) and x["signature"], x
    assert 1 <= len(x["parameters"]) <= 2, x
    for p in x["parameters"]:
        lo, hi = p["range"]
        assert lo <= p["typical"] <= hi and p["unit"] and p["name"], p
assert [x for x in e if not x["changes_outcomes"]], "no trace-only effect"
PY
"$perch" effects | grep -q "pad_slip" || fail "effects (text) lacks pad_slip"

# --- bad input -------------------------------------------------------------------------
cat >"$tmp/design.yaml" <<'YAML'
name: small
trials_per_condition: 30
scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2}
lapse: 0.01
configurations:
  - name: vertical
    normal_velocity: {values: [1.0, 1.5, 2.0, 2.4, 2.8, 3.2]}
    tangential_velocity: {values: [0.0, 0.6]}
  - name: inverted
    normal_velocity: {values: [0.8, 1.1, 1.4, 1.7, 2.0, 2.4]}
    tangential_velocity: {values: [0.0, 0.6]}
YAML
out=$("$perch" synth --design "$tmp/design.yaml" --effect latch_bounce.max_sped=2 --out "$tmp/x.csv" 2>&1); rc=$?
[ $rc = 2 ] && echo "$out" | grep -q "max_speed" && [ ! -e "$tmp/x.csv" ] \
  && ok "synth: unknown parameter refused (exit 2, names max_speed, nothing written)" || fail "synth bad effect: rc=$rc $out"
printf 'name: x\ntrials_per_condition: 0\n' >"$tmp/bad-design.yaml"
out=$("$perch" synth --design "$tmp/bad-design.yaml" --out "$tmp/x.csv" 2>&1); rc=$?
[ $rc = 2 ] && echo "$out" | grep -q "bad-design.yaml" && echo "$out" | grep -q "trials_per_condition" \
  && ok "synth: bad design names file and field" || fail "synth bad design: rc=$rc $out"
printf 'trial,configuration,normal_velocity_m_s,tangential_velocity_m_s,outcome\n1,vertical,1.2,0,success\n2,vertical,-1,0,success\n3,vertical,1.2,0,perched\n' >"$tmp/bad.csv"
out=$("$perch" calibrate --measured "$tmp/bad.csv" --out "$tmp/bad-out" 2>&1); rc=$?
[ $rc = 2 ] && echo "$out" | grep -q "bad.csv:3:" && echo "$out" | grep -q "bad.csv:4:" && [ ! -e "$tmp/bad-out" ] \
  && ok "calibrate: every bad row named by line, nothing written" || fail "calibrate bad trials: rc=$rc $out"

# --- a small calibration end to end ---------------------------------------------------
"$perch" synth --design "$tmp/design.yaml" --effect latch_bounce.max_speed=1.8 --seed 4 \
  --out "$tmp/trials.csv" >/dev/null || fail "synth"
"$perch" calibrate --measured "$tmp/trials.csv" --out "$tmp/cal" --samples 48 --quiet \
  --candidates latch_bounce truss_friction limit_scale >"$tmp/cal.txt" 2>&1 || fail "calibrate: $(cat "$tmp/cal.txt")"
for f in calibration.json report.md model.yaml discrepancy.png discrepancy.svg predictive.csv \
         posterior/draw-0.yaml envelope-before/envelope.csv envelope-after/envelope.csv envelope-after/envelope.png; do
  [ -s "$tmp/cal/$f" ] || fail "calibrate did not write $f"
done
python3 - "$tmp/cal/calibration.json" <<'PY' && ok "calibrate names latch_bounce (max_speed within 25% of 1.8) and the held-out gap shrinks" || fail "calibrate result: $(head -c 600 "$tmp/cal/calibration.json")"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["verdict"] == "named" and j["effect"] == "latch_bounce", (j["verdict"], j["effect"])
assert j["effects"][0] == "latch_bounce" and j["steps"][0]["outcome"] == "added", j["steps"]
assert 0 < j["steps"][0]["share_of_discrepancy"] <= 1
p = {x["name"]: x for x in j["parameters"]}["latch_bounce.max_speed"]
assert abs(p["value"] - 1.8) / 1.8 < 0.25, p
lo, hi = p["interval95"]
assert lo <= p["value"] <= hi, p
assert j["gap_after"] < 0.5 * j["gap_before"], (j["gap_before"], j["gap_after"])
assert j["before"]["log_loss"] > j["after"]["log_loss"]
for k in ("verdict", "effect", "parameters", "gap_before", "gap_after"):
    assert k in j
PY
grep -q "Verdict: \*\*named\*\*" "$tmp/cal/report.md" || fail "report.md lacks the verdict"
# The written model is a model file other commands accept, with the effect switched on.
"$perch" simulate --model "$tmp/cal/model.yaml" --vn 3.0 --json >"$tmp/sim.json" 2>&1 || fail "simulate --model model.yaml: $(cat "$tmp/sim.json")"
grep -q '"no_latch"' "$tmp/sim.json" && ok "model.yaml loads; with the fitted latch bounce, v_n = 3 m/s does not latch" \
  || fail "model.yaml's effect not active: $(cat "$tmp/sim.json")"
# Threads do not change the result.
"$perch" calibrate --measured "$tmp/trials.csv" --out "$tmp/cal1" --samples 48 --quiet --threads 1 \
  --candidates latch_bounce truss_friction limit_scale --no-envelopes >/dev/null 2>&1 || fail "calibrate --threads 1"
python3 - "$tmp/cal/calibration.json" "$tmp/cal1/calibration.json" <<'PY' && ok "calibration.json's numbers identical with 1 and 2 threads" || fail "threads change the calibration"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for k in ("timing_s", "trajectories"):
    a.pop(k); b.pop(k)
assert a == b
PY
# Score-only: the true model scores better than the paper's on these trials.
printf 'effects:\n  latch_bounce: {enabled: true, max_speed: 1.8}\n' >"$tmp/truth.yaml"
"$perch" calibrate --measured "$tmp/trials.csv" --model "$tmp/truth.yaml" --score-only --out "$tmp/t" --samples 48 --quiet >/dev/null 2>&1 || fail "score-only truth"
"$perch" calibrate --measured "$tmp/trials.csv" --score-only --out "$tmp/p" --samples 48 --quiet >/dev/null 2>&1 || fail "score-only paper"
python3 -c "
import json,sys
t=json.load(open('$tmp/t/calibration.json'))['deviance']; p=json.load(open('$tmp/p/calibration.json'))['deviance']
sys.exit(0 if t < p else 1)" && ok "--score-only: the generating model's deviance is below the paper model's" || fail "score-only ordering"

# --out: an earlier calibration of the same trials is replaced; anything else is refused
# (exit 2, nothing touched) unless --force.
"$perch" calibrate --measured "$tmp/trials.csv" --score-only --out "$tmp/p" --samples 48 --quiet >/dev/null 2>&1 \
  && ok "--out: an earlier calibration of the same trials is replaced" || fail "re-run into its own --out refused"
head -n -1 "$tmp/trials.csv" >"$tmp/other-trials.csv"  # another campaign: one trial fewer
"$perch" calibrate --measured "$tmp/other-trials.csv" --score-only --out "$tmp/p" --samples 48 --quiet >"$tmp/o.out" 2>"$tmp/o.err"
rc=$?
[ "$rc" = 2 ] && grep -q "already holds the calibration of another trials file" "$tmp/o.err" && grep -q -- "--force" "$tmp/o.err" \
  && ok "--out holding another campaign's calibration: exit 2, says so and names --force" || fail "other campaign's --out: rc $rc $(cat "$tmp/o.err")"
mkdir -p "$tmp/notes"; echo "my lab notes" >"$tmp/notes/notes.txt"
"$perch" calibrate --measured "$tmp/trials.csv" --score-only --out "$tmp/notes" --samples 48 --quiet >/dev/null 2>"$tmp/n.err"
rc=$?
[ "$rc" = 2 ] && grep -q "notes.txt" "$tmp/n.err" && [ "$(cat "$tmp/notes/notes.txt")" = "my lab notes" ] && [ ! -e "$tmp/notes/calibration.json" ] \
  && ok "--out holding other files: exit 2 naming them, nothing written" || fail "non-empty --out: rc $rc $(cat "$tmp/n.err")"
"$perch" calibrate --measured "$tmp/trials.csv" --score-only --out "$tmp/notes" --samples 48 --quiet --force >/dev/null 2>&1 \
  && [ -f "$tmp/notes/calibration.json" ] && ok "--force writes into it" || fail "--force"

# --- ambiguous: a campaign that only flies slow approaches cannot tell two effects apart -
cat >"$tmp/slow.yaml" <<'YAML'
name: low-speed-only
trials_per_condition: 30
scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2}
lapse: 0.01
configurations:
  - name: vertical
    normal_velocity: {min: 0.4, max: 1.2, count: 9}
    tangential_velocity: {values: [0.0]}
YAML
"$perch" synth --design "$tmp/slow.yaml" --effect truss_friction.force=1.5 --seed 2 --out "$tmp/slow.csv" >/dev/null || fail "synth slow"
"$perch" calibrate --measured "$tmp/slow.csv" --out "$tmp/slow" --quiet --no-envelopes >/dev/null 2>&1 || fail "calibrate slow"
python3 - "$tmp/slow/calibration.json" <<'PY' && ok "slow-only campaign: ambiguous between truss_friction and another, with separating trials outside the flown range" || fail "ambiguous case: $(head -c 400 "$tmp/slow/calibration.json")"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["verdict"] == "ambiguous", j["verdict"]
assert "truss_friction" in j["effect"] and len(j["effect"]) >= 2, j["effect"]
s = j["separating_trials"]
assert len(s) >= 3 and all(x["trials_to_separate"] >= 5 for x in s)
assert max(x["normal_velocity"] for x in s) > 1.2 and s[0]["total_variation"] > 0.3, s
PY
grep -q "Trials that would separate the rivals" "$tmp/slow/report.md" || fail "report lacks separating trials"

# --- the paper's 17/20: one condition, modes not recorded ---------------------------------
ex="$src/client/examples/microspine-17-of-20"
"$perch" calibrate --measured "$ex/trials.csv" --scatter 0.15 0.1 5 --out "$tmp/m17" --quiet \
  --no-envelopes >"$tmp/m17.txt" 2>&1 || fail "calibrate 17/20: $(cat "$tmp/m17.txt")"
python3 - "$tmp/m17/calibration.json" <<'PY' && ok "17/20: a discrepancy (baseline p < 0.01, lapse fixed, predictive interval widened by the misfit), ambiguous among candidates incl. spine_engagement, separating trials beyond the flown speed" || fail "17/20: $(head -c 400 "$tmp/m17/calibration.json")"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["before"]["gof_p"] < 0.01, j["before"]["gof_p"]
assert j["lapse_policy"].startswith("fixed at 0.01"), j["lapse_policy"]
assert 0.1 < j["lapse_alone"] < 0.2, j["lapse_alone"]
# 20 trials cannot carry a name (no candidate can gain 6 AICc on one condition), but they
# do say something: a discrepancy, and which effects would explain it.
assert j["verdict"] == "ambiguous", j["verdict"]
assert "spine_engagement" in j["effect"] and len(j["effect"]) >= 2, j["effect"]
assert j["steps"][0]["would_explain"] == j["effect"]
assert len(j["separating_trials"]) >= 3
assert max(t["normal_velocity"] for t in j["separating_trials"]) > 1.6
cell = j["cells"][0]
lo, hi = cell["predicted_k95"]
# The model says 0.98 but misfits: its predictive interval for 20 new trials is widened by
# the dispersion until it holds what was seen.
assert cell["n"] == 20 and cell["p_before"] > 0.95 and lo <= 17 <= hi <= 20, cell
PY

# --- a success/failure-only campaign from the independent twin ---------------------------
twin="$(dirname "$perch")/perch-twin"
"$twin" synth --design "$tmp/design.yaml" --seed 3 --perturb 3 --modeless \
  --effect pad_slip.max_travel=0.004 --out "$tmp/modeless.csv" 2>/dev/null || fail "twin synth modeless"
grep -q ",failure," "$tmp/modeless.csv" && ! grep -q ",no_latch," "$tmp/modeless.csv" || fail "modeless campaign has modes"
"$perch" calibrate --measured "$tmp/modeless.csv" --out "$tmp/ml" --samples 48 --quiet --no-envelopes \
  --candidates pad_slip truss_friction limit_scale >/dev/null 2>&1 || fail "calibrate modeless"
python3 - "$tmp/ml/calibration.json" <<'PY' && ok "modeless twin campaign (no slip outcome to give it away): lapse fixed, pad_slip named from success/failure alone" || fail "modeless: $(head -c 300 "$tmp/ml/calibration.json")"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["lapse_policy"].startswith("fixed"), j["lapse_policy"]
assert j["verdict"] == "named" and j["effects"][0] == "pad_slip", (j["verdict"], j["effects"])
p = {x["name"]: x for x in j["parameters"]}["pad_slip.max_travel"]
assert abs(p["value"] - 0.004) / 0.004 < 0.5, p
assert j["gap_after"] < 0.6 * j["gap_before"], (j["gap_before"], j["gap_after"])
PY

finish "calibration cli"

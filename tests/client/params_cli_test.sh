#!/usr/bin/env bash
# `perch params`: every parameter of the schema listed with value, unit, range and meaning;
# the names are the ones --set accepts; --model/--gripper/--set show their values; --yaml
# writes a commented model file that reads back as the same model.
# Usage: params_cli_test.sh PATH/TO/perch SOURCE_DIR
set -u
perch=$1
src=$2
. "$(dirname "$0")/cli_testlib.sh"

"$perch" params --json >"$tmp/p.json" || fail "perch params --json"
# Checked against the schema's text (not against Perch's reflection): every (doc) string of
# model.proto and effects.proto is some parameter's meaning, and a few known entries.
python3 - "$tmp/p.json" "$src" <<'PY' && ok "params --json covers the schema" || fail "params --json"
import json, re, sys
params = {p["name"]: p for p in json.load(open(sys.argv[1]))["parameters"]}
docs = {p["doc"] for p in params.values()}
for proto in ["model.proto", "effects.proto"]:
    # (the touchdown conditions, message Scenario, are --vn/--vt/... and sweep axes, not
    # model parameters)
    text = open(f"{sys.argv[2]}/proto/perch/v1/{proto}").read().split("message Scenario")[0]
    # field docs only (effect_doc is a message option)
    for d in re.findall(r'[^_]\(doc\) = "([^"]*)"', text):
        assert d in docs, (proto, d)
m = params["body.mass"]
assert (m["value"], m["unit"], m["min"], m["max"]) == (0.12, "kg", 0.005, 10), m
assert m["doc"] == "vehicle mass m"
assert params["foam.normal_damping"]["unit"] == "N s/m"
assert params["solver.method"]["choices"] == ["adams", "bdf", "erk_dp"], params["solver.method"]
assert set(params["gripper.preset"]["choices"]) == {"dry-adhesive", "microspine"}
assert params["effects.pad_slip.enabled"]["type"] == "boolean"
assert all(p["value"] == p["default"] for p in params.values())
assert len(params) >= 50, len(params)
PY

# Every listed number is a name --set accepts (set to its own value: the model is unchanged).
sets=$(python3 -c "
import json,sys
for p in json.load(open('$tmp/p.json'))['parameters']:
    if p['type'] in ('number', 'integer') and p['value'] is not None: print('--set', '%s=%r' % (p['name'], p['value']))
")
# shellcheck disable=SC2086
"$perch" params --json $sets >"$tmp/p2.json" 2>"$tmp/err" && cmp -s "$tmp/p.json" "$tmp/p2.json" \
  && ok "every listed number round-trips through --set" || { fail "--set round trip"; head -3 "$tmp/err"; }

# Text: a header, one line per parameter, units and meanings; changed values starred.
"$perch" params foam --set foam.stiffness=90 >"$tmp/foam.txt" || fail "params foam"
grep -qE '^foam.stiffness +\*90 +N/m +0 .. 100000 +k_f per pair' "$tmp/foam.txt" \
  && ! grep -q '^body' "$tmp/foam.txt" && grep -qE '^foam.normal_damping +[0-9.]+ +N s/m' "$tmp/foam.txt" \
  && ok "params PREFIX: table with the changed value starred" || { fail "params text"; cat "$tmp/foam.txt"; }
"$perch" params --gripper microspine gripper.truss.truss_angle >"$tmp/g.txt" \
  && grep -qE '^gripper.truss.truss_angle +\*45 +deg' "$tmp/g.txt" \
  && ok "params --gripper microspine shows the preset's values" || { fail "--gripper"; cat "$tmp/g.txt"; }
printf 'foam:\n  normal_damping: 4.2\n' >"$tmp/gear.yaml"
"$perch" params --model "$tmp/gear.yaml" foam.normal_damping | grep -qE '^foam.normal_damping +\*4.2 ' \
  && ok "params --model" || fail "params --model"
"$perch" params nosuch 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "no parameter starts with 'nosuch'" "$tmp/err" && ok "unknown prefix: exit 2" || fail "unknown prefix (rc $rc)"
"$perch" params --set foam.stifness=1 2>"$tmp/err"; rc=$?
[ "$rc" = 2 ] && grep -q "did you mean 'stiffness'" "$tmp/err" && ok "bad --set refused" || fail "bad --set (rc $rc)"

# --yaml: a commented model file (units and ranges), which reads back as the same model.
"$perch" params --yaml --gripper microspine --set foam.stiffness=90 >"$tmp/model.yaml" || fail "--yaml"
grep -qE '^  mass: 0.12  # kg, 0.005 to 10: vehicle mass m$' "$tmp/model.yaml" \
  && grep -qE '^  method: erk_dp  # one of: adams, bdf, erk_dp$' "$tmp/model.yaml" \
  && ok "--yaml carries units, ranges and meanings as comments" || { fail "--yaml comments"; head -20 "$tmp/model.yaml"; }
"$perch" params --json --gripper microspine --set foam.stiffness=90 | python3 -c "import json,sys; [print(p['name'], p['value']) for p in json.load(sys.stdin)['parameters']]" >"$tmp/a"
"$perch" params --json --model "$tmp/model.yaml" | python3 -c "import json,sys; [print(p['name'], p['value']) for p in json.load(sys.stdin)['parameters']]" >"$tmp/b"
cmp -s "$tmp/a" "$tmp/b" && grep -q "truss_angle 45" "$tmp/b" && ok "--yaml reads back as the same model (--model)" \
  || { fail "--yaml round trip"; diff "$tmp/a" "$tmp/b" | head; }

finish "params cli"

#!/usr/bin/env bash
# The --set rule: a command-line --set on a parameter the sweep puts uncertainty on is
# refused (exit 2, the conflicting uncertainty entry named with file:line and the fix),
# by `perch run` and `perch submit` alike, before any work or any coordinator; a --set on
# a parameter without uncertainty still changes the data.
# Usage: set_rule_cli_test.sh PATH/TO/perch SOURCE_DIR
set -u
perch=$1
src=$2
. "$(dirname "$0")/cli_testlib.sh"

cat >"$tmp/small.yaml" <<YAML
extends: $src/client/examples/vertical-wall.yaml
name: small
samples_per_cell: 4
normal_velocity: {min: 0.2, max: 3.6, count: 6}
tangential_velocity: {min: 0.0, max: 1.0, count: 2}
YAML

for cmd in run submit; do
  out="$tmp/$cmd.out"
  if [ $cmd = run ]; then
    "$perch" run "$tmp/small.yaml" --set foam.normal_damping=4.2 --out "$tmp/never" --quiet >"$out" 2>&1
  else
    PERCH_DDS_DOMAIN=231 "$perch" submit "$tmp/small.yaml" --set foam.normal_damping=4.2 >"$out" 2>&1
  fi
  rc=$?
  if [ $rc = 2 ] && grep -q "vertical-wall.yaml:15:.*uncertainty\[1\]" "$out" &&
     grep -q -- "--set foam.normal_damping=4.2" "$out" && grep -q "log_normal" "$out" &&
     grep -q "fig11-2x-normal-damping.yaml" "$out"; then
    ok "perch $cmd --set on an uncertain parameter: exit 2 naming uncertainty[1] and the fix"
  else
    fail "perch $cmd --set on an uncertain parameter: exit $rc"; cat "$out"
  fi
done
[ -e "$tmp/never" ] && fail "perch run wrote outputs for a refused sweep"

# A --set on a parameter without uncertainty changes the data.
"$perch" run "$tmp/small.yaml" --out "$tmp/base" --quiet >/dev/null || fail "base run"
"$perch" run "$tmp/small.yaml" --set foam.tangential_damping=9 --out "$tmp/set" --quiet >/dev/null ||
  fail "run --set foam.tangential_damping"
if ! cmp -s <(grep -v '^#' "$tmp/base/envelope.csv") <(grep -v '^#' "$tmp/set/envelope.csv"); then
  ok "--set on a parameter without uncertainty changes the envelope"
else
  fail "--set foam.tangential_damping=9 left the envelope unchanged"
fi
finish set_rule_cli_test

#!/usr/bin/env bash
# The large-envelope path (client/envelope/large_envelope.h) on a deterministic slice: the
# threshold lowered with PERCH_LARGE_ENVELOPE_CELLS so a 3 x 14 x 5 sweep (210 cells) is
# "large". Its envelope.csv is byte-identical to the inline run's; envelope.json is the
# summary (perch.envelope-summary.v1: no cells, cells_file = envelope.csv, per-panel counts
# equal to the CSV's); envelope.svg holds one raster image per panel instead of a rectangle
# per cell; `perch envelope DIR` and `perch compare` read it back as they read the inline
# form; a broken CSV row is refused naming the file and line. The inline envelope.json is
# exactly nlohmann's dump of itself (the streamed writer adds or loses no byte).
# Usage: large_envelope_cli_test.sh PATH/TO/perch SOURCE_DIR
set -u
perch=$1
src=$2
. "$(dirname "$0")/cli_testlib.sh"

cat >"$tmp/slice.yaml" <<YAML
extends: $src/client/examples/fig9-configurations.yaml
name: large-slice
samples_per_cell: 12
normal_velocity: {min: 0.4, max: 3.0, count: 14}
tangential_velocity: {min: 0.0, max: 0.8, count: 5}
YAML

"$perch" run "$tmp/slice.yaml" --out "$tmp/inline" --quiet >/dev/null || fail "inline run"
PERCH_LARGE_ENVELOPE_CELLS=100 "$perch" run "$tmp/slice.yaml" --out "$tmp/large" --quiet >/dev/null ||
  fail "large run"
cmp -s "$tmp/inline/envelope.csv" "$tmp/large/envelope.csv" &&
  ok "envelope.csv of the large form = the inline run's, byte for byte" || fail "envelope.csv differs"
cmp -s "$tmp/inline/envelope.csv-metadata.json" "$tmp/large/envelope.csv-metadata.json" &&
  ok "CSV sidecar unchanged" || fail "sidecar differs"

/usr/bin/python3 - "$tmp" <<'PY' && ok "envelope.json: summary, cells in envelope.csv; inline form canonical" || fail "envelope.json forms"
import csv, json, sys
t = sys.argv[1]
inline_text = open(t + "/inline/envelope.json").read()
inline = json.loads(inline_text)
assert inline["format"] == "perch.envelope.v1" and len(inline["cells"]) == 210
# The streamed inline writer gives exactly the one-shot dump (indent 1, key order kept).
assert json.dumps(inline, indent=1, ensure_ascii=False) + "\n" == inline_text, "not canonical"
large = json.load(open(t + "/large/envelope.json"))
assert large["format"] == "perch.envelope-summary.v1", large["format"]
assert "cells" not in large
assert large["cells_file"] == {"path": "envelope.csv", "format": "perch.envelope.csv.v2", "rows": 210}
for k in ("provenance", "sweep", "panels"):
    assert large[k] == inline[k], k
rows = list(csv.DictReader(open(t + "/large/envelope.csv")))
assert len(rows) == 210
for s in large["panel_summaries"]:
    conf = large["panels"][s["panel"]]["configuration"]
    mine = [r for r in rows if r["configuration"] == conf]
    assert s["cells"] == len(mine) == 70, s
    assert s["trajectories"] == sum(int(r["n"]) for r in mine) == 70 * 12
    assert s["successes"] == sum(int(r["k"]) for r in mine)
    assert s["success_cells"] == sum(1 for r in mine if float(r["p_hat"]) >= 0.5)
    assert s["uncertain_cells"] == sum(int(r["uncertain_boundary"]) for r in mine)
    assert s["cells_not_run"] == 0
PY

/usr/bin/python3 - "$tmp" <<'PY' && ok "envelope.svg: one embedded raster per panel, no per-cell rectangles" || fail "raster svg"
import sys, os
t = sys.argv[1]
big, small = open(t + "/large/envelope.svg").read(), open(t + "/inline/envelope.svg").read()
assert big.count("<image") == 3, big.count("<image")
assert "data:image/png;base64," in big
assert small.count("<image") == 0
assert len(big) < len(small), (len(big), len(small))
assert os.path.getsize(t + "/large/envelope.png") > 10000
PY

"$perch" envelope "$tmp/inline" >"$tmp/inline.txt" 2>&1 || fail "perch envelope inline"
"$perch" envelope "$tmp/large" >"$tmp/large.txt" 2>&1 || fail "perch envelope large"
diff "$tmp/inline.txt" "$tmp/large.txt" >/dev/null &&
  ok "perch envelope DIR reads the large form as the inline one" || fail "perch envelope differs: $(diff "$tmp/inline.txt" "$tmp/large.txt" | head -5)"
"$perch" compare "$tmp/inline" "$tmp/large" --out "$tmp/cmp" >"$tmp/cmp.txt" 2>&1 &&
  grep -q '"cells_gained": 0' "$tmp/cmp/compare.json" &&
  ok "perch compare: inline vs large form, nothing gained or lost" || fail "compare: $(head -5 "$tmp/cmp.txt")"

cp -r "$tmp/large" "$tmp/broken"
sed -i '5s/^3,vertical,/3,ceiling,/' "$tmp/broken/envelope.csv"
out=$("$perch" envelope "$tmp/broken" 2>&1)
[ $? != 0 ] && grep -q "envelope.csv:5:" <<<"$out" &&
  ok "a CSV row that does not fit the panels is refused with file:line" || fail "broken row: $out"

finish large_envelope_cli_test

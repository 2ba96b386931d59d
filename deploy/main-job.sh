#!/usr/bin/env bash
# The main job: set up, build, and simulate the paper's typical perch on a vertical wall
# (v_n 1.4 m/s, v_t 0.3 m/s), printing the outcome and figures, with a 1 kHz trace in
# out/trace.csv.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/build.sh
mkdir -p out
build/bin/perch simulate --surface vertical --vn 1.4 --vt 0.3 --trace out/trace.csv
echo "trace: $(pwd)/out/trace.csv"

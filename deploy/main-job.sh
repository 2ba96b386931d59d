#!/usr/bin/env bash
# The main job: set up, build, and run the vertical-wall landing envelope of Fig. 9 (36 x 21
# cells x 20 Monte Carlo samples with parameter uncertainty and launcher scatter), embedded
# in one process; the envelope lands in out/vertical-wall/ (envelope.png is the picture).
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/build.sh
build/bin/perch run client/examples/vertical-wall.yaml --out out/vertical-wall
build/bin/perch envelope out/vertical-wall
echo "picture: $(pwd)/out/vertical-wall/envelope.png"

#!/usr/bin/env bash
# The test command: set up, build, and run every test (ctest). Tests start the processes
# they need themselves (loopback only); nothing else has to be running.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/build.sh
cd build
ctest --output-on-failure -j"$(nproc)" --timeout 900

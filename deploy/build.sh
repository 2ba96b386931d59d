#!/usr/bin/env bash
# Sets up a machine (deploy/setup.sh: Debian packages as root, the -O2 SUNDIALS) and builds
# Perch into build/ (binaries in build/bin/). Extra arguments go to CMake's configure step.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "$(id -u)" = 0 ]; then
  deploy/setup.sh
else
  deploy/setup.sh --no-apt
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPERCH_DEPS="${PERCH_DEPS:-/opt/perch-deps}" "$@" >/dev/null
cmake --build build -j"$(nproc)"

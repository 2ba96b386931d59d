#!/usr/bin/env bash
# Perch setup for a fresh Debian 12 (bookworm) machine.
#
#   deploy/setup.sh            install Debian packages (as root) and build the -O2 SUNDIALS
#   deploy/setup.sh --no-apt   only build SUNDIALS (packages already present)
#   deploy/setup.sh --build-only  only the packages that build perch, perch-coordinator and
#                              perch-worker (BUILD_PACKAGES), then SUNDIALS: the image's
#                              build stage (deploy/docker/Dockerfile) runs this
#
# Why the local SUNDIALS: Debian's libsundials is compiled without optimisation; CVODE
# runs ~2.7x slower than the same 6.4.1 source built with -O2. We build CVODE and ARKODE
# from Debian's own source package (apt-get source sundials, 6.4.1+dfsg1) into
# $PERCH_DEPS (default /opt/perch-deps) once and reuse it on later runs. The system
# library stays available as a fallback: configure with -DPERCH_SUNDIALS=system.
set -euo pipefail

PERCH_DEPS=${PERCH_DEPS:-/opt/perch-deps}
SUNDIALS_PREFIX="$PERCH_DEPS/sundials-6.4.1-O2"
do_apt=1
build_only=0
case "${1:-}" in
  --no-apt) do_apt=0 ;;
  --build-only) build_only=1 ;;
esac

# What the three binaries need to build (configured with -DPERCH_PYTHON=OFF; idlc is in cyclonedds-tools; CMake
# requires GTest and benchmark at configure time; ccache: the image build keeps its
# compiler cache in a BuildKit cache mount).
BUILD_PACKAGES=(
  g++ make cmake pkg-config git dpkg-dev ca-certificates ccache
  cyclonedds-dev cyclonedds-tools libeigen3-dev
  libprotobuf-dev protobuf-compiler libspdlog-dev libfmt-dev
  libcli11-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev
  libsqlite3-dev libyaml-cpp-dev librandom123-dev libboost-math-dev
  libnlopt-cxx-dev libnlopt-dev libcairo2-dev libcpp-httplib-dev libssl-dev
)
PACKAGES=(
  "${BUILD_PACKAGES[@]}"
  libsundials-dev
  sqlite3
  iproute2 procps openssl python3
  python3-yaml yamllint docker-compose systemd
  python3-pandas zsh bash-completion man-db
  # the dashboard's browser tests (tests/web), the REST API's TLS (cpp-httplib + OpenSSL) and
  # the DDS Security identity of a worker (its certificate's CN, service/transport/dds_identity.cc)
  chromium chromium-driver python3-selenium libssl-dev
  # the Python package (import perch, client/python): pybind11 and what its results use
  pybind11-dev python3-pybind11 python3-dev python3-numpy python3-matplotlib python3-pytest
  # the image test (tests/deploy/test_docker_image.py): a real Docker engine and the
  # debian:bookworm base made from Debian's mirror (no image registry is needed)
  docker.io debootstrap
)
[ "$build_only" = 1 ] && PACKAGES=("${BUILD_PACKAGES[@]}")

log() { printf '[setup] %s\n' "$*"; }

if [ "$do_apt" = 1 ]; then
  if [ "$(id -u)" != 0 ]; then
    echo "deploy/setup.sh: installing packages needs root (run with sudo, or pass --no-apt" \
         "if the packages listed in this script are already installed)" >&2
    exit 1
  fi
  missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    log "installing ${#missing[@]} Debian packages: ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
  else
    log "all Debian packages present"
  fi
fi

if [ -f "$SUNDIALS_PREFIX/.perch-built" ]; then
  log "optimised SUNDIALS already in $SUNDIALS_PREFIX"
  exit 0
fi

# --- fetch Debian's SUNDIALS source package -------------------------------------------
src_root="$PERCH_DEPS/src"
mkdir -p "$src_root"
if ! ls -d "$src_root"/sundials-6.4.1*/ >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && ! grep -rqs '^Types:.*deb-src' /etc/apt/sources.list.d/ &&
     ! grep -qs '^deb-src' /etc/apt/sources.list; then
    log "adding a deb-src entry for bookworm main"
    cat >/etc/apt/sources.list.d/perch-deb-src.sources <<'EOF'
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: bookworm
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
    apt-get update -qq
  fi
  log "apt-get source sundials"
  (cd "$src_root" && apt-get source -qq --download-only sundials=6.4.1+dfsg1-3 >/dev/null 2>&1 ||
     apt-get source -qq --download-only sundials)
  (cd "$src_root" && dpkg-source -x --no-check ./sundials_6.4.1*.dsc >/dev/null)
fi
src_dir=$(ls -d "$src_root"/sundials-6.4.1*/ | head -n 1)

# --- build CVODE + ARKODE, serial vectors, dense solvers, -O2 --------------------------
build_dir="$PERCH_DEPS/build-sundials"
rm -rf "$build_dir"
log "building SUNDIALS (CVODE, ARKODE) with -O2 into $SUNDIALS_PREFIX"
cmake -S "$src_dir" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_C_FLAGS_RELEASE="-O2 -DNDEBUG" \
  -DCMAKE_INSTALL_PREFIX="$SUNDIALS_PREFIX" -DCMAKE_INSTALL_LIBDIR=lib \
  -DBUILD_SHARED_LIBS=OFF -DBUILD_STATIC_LIBS=ON -DCMAKE_POSITION_INDEPENDENT_CODE=ON \
  -DBUILD_ARKODE=ON -DBUILD_CVODE=ON -DBUILD_CVODES=OFF -DBUILD_IDA=OFF -DBUILD_IDAS=OFF \
  -DBUILD_KINSOL=OFF -DEXAMPLES_ENABLE_C=OFF -DEXAMPLES_ENABLE_CXX=OFF \
  -DEXAMPLES_INSTALL=OFF -DENABLE_MPI=OFF -DENABLE_OPENMP=OFF -DBUILD_FORTRAN_MODULE_INTERFACE=OFF \
  >"$PERCH_DEPS/sundials-configure.log" 2>&1
cmake --build "$build_dir" -j"$(nproc)" >"$PERCH_DEPS/sundials-build.log" 2>&1
cmake --install "$build_dir" >/dev/null 2>&1
touch "$SUNDIALS_PREFIX/.perch-built"
rm -rf "$build_dir"
log "optimised SUNDIALS installed in $SUNDIALS_PREFIX"

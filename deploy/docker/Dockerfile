# Perch images, Debian 12. Build from the repository root (BuildKit: Docker 23 and later
# use it by default; on Debian 12's docker.io 20.10 set DOCKER_BUILDKIT=1):
#
#   DOCKER_BUILDKIT=1 docker build --network host -f deploy/docker/Dockerfile -t perch:latest .
#
# Stage "build" is Debian with the compilers; it runs deploy/setup.sh --build-only (the
# script a lab machine runs, limited to the packages the three binaries need, and the -O2
# SUNDIALS) and builds the three binaries with ccache in a BuildKit cache mount (a source
# change recompiles only what changed). Stage "runtime" starts again from the minimal base
# with only the shared libraries they link (deploy/docker/runtime-packages.txt, checked
# against the binaries by tests/deploy/test_docker_files.py), no documentation, no apt
# lists or caches, the stripped binaries and the entrypoint. One image serves both roles:
# PERCH_ROLE (or the first argument) picks coordinator or worker. The whole image is built
# and run by tests/deploy/test_docker_image.py.

ARG DEBIAN=debian:bookworm

FROM ${DEBIAN} AS build
# Parallel compile jobs (the test builds with 2 on a 2-core machine).
ARG JOBS=2
WORKDIR /src
# setup.sh alone first: its layer (packages, SUNDIALS build) is reused until it changes.
COPY deploy/setup.sh deploy/setup.sh
RUN deploy/setup.sh --build-only && rm -rf /var/lib/apt/lists/* /opt/perch-deps/src
COPY . .
RUN --mount=type=cache,target=/root/.ccache \
    rm -rf build build-* \
 && cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DPERCH_DEPS=/opt/perch-deps \
      -DPERCH_PYTHON=OFF -DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache \
 && cmake --build /build -j"${JOBS}" --target perch perch-coordinator perch-worker \
 && strip /build/bin/perch /build/bin/perch-coordinator /build/bin/perch-worker

FROM ${DEBIAN} AS runtime
COPY deploy/docker/runtime-packages.txt /tmp/runtime-packages.txt
# dpkg leaves out documentation, man pages and translations (as Debian's -slim images do).
RUN printf '%s\n' 'path-exclude /usr/share/doc/*' 'path-include /usr/share/doc/*/copyright' \
      'path-exclude /usr/share/man/*' 'path-exclude /usr/share/info/*' \
      'path-exclude /usr/share/locale/*' 'path-exclude /usr/share/lintian/*' \
      >/etc/dpkg/dpkg.cfg.d/perch-slim \
 && apt-get update -qq \
 && grep -v '^#' /tmp/runtime-packages.txt | xargs \
      env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/cache/debconf/*-old /var/log/* \
      /tmp/runtime-packages.txt \
 && useradd --system --uid 10001 --home-dir /var/lib/perch --create-home perch
COPY --from=build /build/bin/perch /build/bin/perch-coordinator /build/bin/perch-worker /usr/local/bin/
COPY deploy/docker/entrypoint.sh /usr/local/bin/perch-entrypoint
COPY deploy/docker/cyclone-config.sh /usr/local/bin/perch-cyclone-config
COPY deploy/cyclonedds/ /etc/perch/cyclonedds/
# Not root: the service needs no privilege. /var/lib/perch holds the database (a volume).
USER perch
WORKDIR /var/lib/perch
VOLUME /var/lib/perch
# /metrics and /healthz of the coordinator. DDS uses UDP 7400 + 250 x domain + ...: with
# unicast discovery containers reach each other on their network, no ports are published.
EXPOSE 9464
ENV PERCH_DB=/var/lib/perch/perch.sqlite PERCH_RUN_DIR=/tmp/perch PERCH_INTERFACE=auto
COPY deploy/docker/healthcheck.sh /usr/local/bin/perch-healthcheck
COPY deploy/docker/peer-check.sh /usr/local/bin/perch-peer-check
HEALTHCHECK --interval=10s --timeout=5s CMD ["/usr/local/bin/perch-healthcheck"]
ENTRYPOINT ["/usr/local/bin/perch-entrypoint"]

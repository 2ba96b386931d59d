# Perch images, Debian 12. Build from the repository root:
#
#   docker build -f deploy/docker/Dockerfile -t perch:latest .
#
# Stage "build" is a full Debian with the compilers; it runs deploy/setup.sh (the same
# script a lab machine runs: Debian packages and the -O2 SUNDIALS) and builds the three
# binaries. Stage "runtime" has only the shared libraries they link
# (deploy/docker/runtime-packages.txt, checked against the binaries by
# tests/deploy/test_docker_files.py), the binaries and the entrypoint. One image serves
# both roles: PERCH_ROLE (or the first argument) picks coordinator or worker.

ARG DEBIAN=debian:bookworm

FROM ${DEBIAN} AS build
WORKDIR /src
# setup.sh alone first: its layer (packages, SUNDIALS build) is reused until it changes.
COPY deploy/setup.sh deploy/setup.sh
RUN deploy/setup.sh && rm -rf /var/lib/apt/lists/* /opt/perch-deps/src
COPY . .
RUN rm -rf build build-* \
 && cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DPERCH_DEPS=/opt/perch-deps \
 && cmake --build /build -j"$(nproc)" --target perch perch-coordinator perch-worker \
 && strip /build/bin/perch /build/bin/perch-coordinator /build/bin/perch-worker

FROM ${DEBIAN} AS runtime
COPY deploy/docker/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update -qq \
 && grep -v '^#' /tmp/runtime-packages.txt | xargs \
      env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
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

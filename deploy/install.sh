#!/usr/bin/env bash
# Installs Perch on a lab machine: the three binaries, the container entry/config scripts,
# the Cyclone DDS configs, example settings files and the systemd units.
#
#   deploy/install.sh [--prefix /usr/local] [--bin-dir build/bin] [--destdir DIR]
#                     [--unit-dir /etc/systemd/system]
#
# --destdir stages everything under DIR (packaging, tests) with paths inside the files as
# for the real prefix. Existing settings (cyclonedds.xml, *.env) are never overwritten.
# Afterwards, as root: systemctl daemon-reload && systemctl enable --now perch-coordinator
# (on the coordinator's machine) or perch-worker@main (on each worker machine).
set -euo pipefail

src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
prefix=/usr/local
bin_dir="$src/build/bin"
destdir=""
unit_dir=/etc/systemd/system

fail() { echo "deploy/install.sh: $*" >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --prefix) prefix=${2:?--prefix needs a directory}; shift 2 ;;
    --bin-dir) bin_dir=${2:?--bin-dir needs a directory}; shift 2 ;;
    --destdir) destdir=${2:?--destdir needs a directory}; shift 2 ;;
    --unit-dir) unit_dir=${2:?--unit-dir needs a directory}; shift 2 ;;
    -h | --help) sed -n '2,13p' "$0"; exit 0 ;;
    *) fail "unknown argument '$1' (see --help)" ;;
  esac
done
case "$prefix" in /*) ;; *) fail "--prefix '$prefix' must be an absolute path" ;; esac
# /usr installs settings in /etc (Debian policy); any other prefix keeps them beside it.
if [ "$prefix" = /usr ]; then sysconf=/etc/perch; else sysconf="$prefix/etc/perch"; fi
docdir="$prefix/share/doc/perch"
for b in perch perch-coordinator perch-worker; do
  [ -x "$bin_dir/$b" ] || fail "$bin_dir/$b is missing: build first (deploy/build.sh) or pass --bin-dir"
done

log() { printf '[install] %s\n' "$*"; }
root="${destdir%/}"
install -d "$root$prefix/bin" "$root$sysconf" "$root$prefix/share/perch/cyclonedds" \
  "$root$docdir" "$root$unit_dir"

for b in perch perch-coordinator perch-worker; do
  install -m 0755 "$bin_dir/$b" "$root$prefix/bin/$b"
done
install -m 0755 "$src/deploy/docker/cyclone-config.sh" "$root$prefix/bin/perch-cyclone-config"
install -m 0755 "$src/deploy/docker/entrypoint.sh" "$root$prefix/bin/perch-entrypoint"
install -m 0644 "$src"/deploy/cyclonedds/*.xml "$root$prefix/share/perch/cyclonedds/"
install -m 0644 "$src/deploy/README.md" "$root$docdir/deploy-README.md"

# Settings: loopback until the admin picks lan.xml or unicast-peers.xml (deploy/README.md):
# a fresh install never talks to the network by surprise.
keep_or_install() {  # FILE MODE CONTENT-SOURCE
  if [ -e "$1" ]; then log "kept existing $1"; else install -m "$2" "$3" "$1"; fi
}
keep_or_install "$root$sysconf/cyclonedds.xml" 0644 "$src/deploy/cyclonedds/loopback.xml"
env_tmp=$(mktemp)
trap 'rm -f "$env_tmp"' EXIT
cat >"$env_tmp" <<ENV
# perch-coordinator.service settings (read by systemd; see $docdir/deploy-README.md)
#PERCH_DDS_CONFIG=$sysconf/cyclonedds.xml
#PERCH_DDS_DOMAIN=0
#PERCH_METRICS_PORT=9464
#PERCH_METRICS_ADDRESS=127.0.0.1
ENV
keep_or_install "$root$sysconf/coordinator.env" 0644 "$env_tmp"
cat >"$env_tmp" <<ENV
# perch-worker@main.service settings (copy to worker-NAME.env for perch-worker@NAME)
#PERCH_DDS_CONFIG=$sysconf/cyclonedds.xml
#PERCH_DDS_DOMAIN=0
#PERCH_THREADS=0
ENV
keep_or_install "$root$sysconf/worker-main.env" 0644 "$env_tmp"

# Units name /usr/local paths; point them at this prefix.
for u in perch-coordinator.service perch-worker@.service; do
  sed -e "s|/usr/local/bin/|$prefix/bin/|g" -e "s|/usr/local/etc/perch|$sysconf|g" \
      -e "s|/usr/local/share/doc/perch|$docdir|g" \
      "$src/deploy/systemd/$u" >"$root$unit_dir/$u"
  chmod 0644 "$root$unit_dir/$u"
done
log "installed into ${destdir:+$destdir}$prefix (settings $sysconf, units $unit_dir)"
[ -n "$destdir" ] || log "next: systemctl daemon-reload && systemctl enable --now perch-coordinator (or perch-worker@main)"

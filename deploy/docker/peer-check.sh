#!/usr/bin/env bash
# Liveness check for a worker: fails when a peer name (PERCH_PEERS) now resolves to another
# address than when the worker started. Cyclone resolves peer names once, at start, so a
# worker whose coordinator was rescheduled to a new IP would never find it again; failing
# this check makes the kubelet restart it, and the restarted worker resolves the new IP.
# The entrypoint wrote the start-time addresses to $PERCH_RUN_DIR/peers.resolved.
set -euo pipefail
file=${PERCH_RUN_DIR:-/tmp/perch}/peers.resolved
[ -r "$file" ] || exit 0  # no named peers recorded: nothing can move
while read -r name addr; do
  now=$(getent hosts "$name" | awk '{print $1; exit}') || now=""
  # Not resolving right now (DNS hiccup, coordinator pod being recreated): not a reason to
  # restart yet; a changed address is.
  if [ -n "$now" ] && [ "$now" != "$addr" ]; then
    echo "peer $name moved from $addr to $now: restart to rediscover it" >&2
    exit 1
  fi
done <"$file"

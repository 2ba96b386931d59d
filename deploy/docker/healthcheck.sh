#!/usr/bin/env bash
# Container health: a coordinator is healthy when its /healthz answers 200 (the database
# accepts writes); a worker container is healthy while its process runs (it is PID 1).
# Plain bash (/dev/tcp): the runtime image has no curl.
set -euo pipefail
[ "${PERCH_ROLE:-}" = coordinator ] || exit 0
port=${PERCH_METRICS_PORT:-9464}
exec 3<>"/dev/tcp/127.0.0.1/$port" || { echo "no coordinator on port $port" >&2; exit 1; }
printf 'GET /healthz HTTP/1.0\r\nHost: localhost\r\n\r\n' >&3
read -r -t 3 status_line <&3 || { echo "no answer from /healthz" >&2; exit 1; }
case "$status_line" in
  *" 200 "*) exit 0 ;;
  *) echo "/healthz: $status_line" >&2; exit 1 ;;
esac

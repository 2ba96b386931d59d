#!/usr/bin/env bash
# Container health: a coordinator is healthy when its /healthz answers 200 (the database
# accepts writes); a worker container is healthy while its process runs (it is PID 1).
# Plain bash (/dev/tcp): the runtime image has no curl.
#
# The role and port come from PID 1's command line when it is the coordinator (the
# entrypoint execs it, so `docker run IMAGE coordinator` without PERCH_ROLE is checked too,
# on the --metrics-port it was really given), else from PERCH_ROLE / PERCH_METRICS_PORT.
set -euo pipefail
role=${PERCH_ROLE:-}
port=${PERCH_METRICS_PORT:-9464}
if [ -r /proc/1/cmdline ]; then
  mapfile -d '' -t argv </proc/1/cmdline || argv=()
  if [ "${#argv[@]}" -gt 0 ] && [ "${argv[0]##*/}" = perch-coordinator ]; then
    role=coordinator
    for ((i = 1; i < ${#argv[@]}; i++)); do
      case "${argv[i]}" in
        --metrics-port) port=${argv[i + 1]:-$port} ;;
        --metrics-port=*) port=${argv[i]#--metrics-port=} ;;
      esac
    done
  fi
fi
[ "$role" = coordinator ] || exit 0
[ "$port" != 0 ] || exit 0  # metrics off: nothing to probe
exec 3<>"/dev/tcp/127.0.0.1/$port" || { echo "no coordinator on port $port" >&2; exit 1; }
printf 'GET /healthz HTTP/1.0\r\nHost: localhost\r\n\r\n' >&3
read -r -t 3 status_line <&3 || { echo "no answer from /healthz" >&2; exit 1; }
case "$status_line" in
  *" 200 "*) exit 0 ;;
  *) echo "/healthz: $status_line" >&2; exit 1 ;;
esac

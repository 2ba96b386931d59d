#!/usr/bin/env bash
# Container entrypoint: starts a Perch coordinator or worker configured from environment
# variables, or runs any other command (a `perch` client) with the same DDS settings.
#
#   entrypoint.sh coordinator [extra perch-coordinator flags]
#   entrypoint.sh worker [extra perch-worker flags]
#   entrypoint.sh perch submit sweep.yaml        (any command: run with the config below)
#   PERCH_ROLE=worker entrypoint.sh               (the role from the environment)
#
# Environment (all optional):
#   PERCH_ROLE            coordinator or worker, when no role is given as the first argument
#   PERCH_DDS_DOMAIN      DDS domain id (default 0); every process of one service uses one
#   PERCH_DDS_CONFIG      a Cyclone config file to use as is (a mounted ConfigMap); when
#                         unset one is written from PERCH_INTERFACE / PERCH_PEERS
#                         (deploy/docker/cyclone-config.sh) into PERCH_RUN_DIR
#   PERCH_INTERFACE       interface for the written config: a name or auto (default auto)
#   PERCH_PEERS           discovery peers for the written config (comma separated): the
#                         coordinator's host or service name, for workers and clients
#   PERCH_WAIT_FOR_PEERS  seconds to wait until every peer name resolves (default 0): in a
#                         cluster a worker may start before the coordinator's DNS name exists,
#                         and Cyclone resolves peer names only once, at start
#   PERCH_DB              coordinator database (default /var/lib/perch/perch.sqlite)
#   PERCH_METRICS_PORT    coordinator /metrics and /healthz port (default 9464; 0: off)
#   PERCH_METRICS_ADDRESS address to serve them on (default 0.0.0.0: probes come from outside)
#   PERCH_API_PORT        coordinator REST API and dashboard port (default 0: off); its
#                         bearer token is kept in PERCH_DB.api-token, beside the database
#   PERCH_API_ADDRESS     address to serve the API on (default 127.0.0.1)
#   PERCH_THREADS         worker threads (default: all cores)
#   PERCH_WORKER_NAME     worker name shown by `perch workers` (default: the host name)
#   PERCH_LOG_JSON        1: JSON-lines logs for log collectors
#   PERCH_BIN_DIR         where the binaries are (default: this script's dir, then PATH)
#   PERCH_RUN_DIR         where the written config goes (default /tmp/perch)
#
# The binary is exec'd: it gets the container's signals (docker stop, kubelet) directly
# and its exit code is the container's.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
fail() { echo "perch entrypoint: $*" >&2; exit 2; }

role=${PERCH_ROLE:-}
case "${1:-}" in
  coordinator | worker) role=$1; shift ;;
  "") ;;
  *) role=command ;;
esac
[ -n "$role" ] || fail "no role: pass coordinator or worker (or a command), or set PERCH_ROLE"
case "$role" in
  coordinator | worker | command) ;;
  *) fail "PERCH_ROLE='$role' is not coordinator or worker" ;;
esac

# Find a binary: PERCH_BIN_DIR, then beside this script (an install), then PATH.
find_bin() {
  local name=$1
  for dir in ${PERCH_BIN_DIR:-} "$here"; do
    [ -x "$dir/$name" ] && { echo "$dir/$name"; return; }
  done
  command -v "$name" || fail "$name not found (set PERCH_BIN_DIR to the directory holding it)"
}

domain=${PERCH_DDS_DOMAIN:-0}
[[ "$domain" =~ ^[0-9]+$ ]] && [ "$domain" -le 232 ] ||
  fail "PERCH_DDS_DOMAIN='$domain' must be a DDS domain id from 0 to 232"
export PERCH_DDS_DOMAIN=$domain

if [ -n "${PERCH_DDS_CONFIG:-}" ]; then
  [ -r "$PERCH_DDS_CONFIG" ] || fail "PERCH_DDS_CONFIG=$PERCH_DDS_CONFIG cannot be read (is the ConfigMap or file mounted?)"
else
  run_dir=${PERCH_RUN_DIR:-/tmp/perch}
  mkdir -p "$run_dir"
  export PERCH_DDS_CONFIG="$run_dir/cyclonedds.xml"
  cfg_tool="$here/cyclone-config.sh"
  [ -x "$cfg_tool" ] || cfg_tool=$(find_bin perch-cyclone-config)  # installed name
  "$cfg_tool" "$PERCH_DDS_CONFIG"
fi

wait_s=${PERCH_WAIT_FOR_PEERS:-0}
if [ "$wait_s" != 0 ]; then
  [[ "$wait_s" =~ ^[0-9]+$ ]] || fail "PERCH_WAIT_FOR_PEERS='$wait_s' must be whole seconds"
  peer_list=${PERCH_PEERS:-}
  for p in ${peer_list//,/ }; do
    deadline=$((SECONDS + wait_s))
    until getent hosts "$p" >/dev/null; do
      [ "$SECONDS" -lt "$deadline" ] ||
        fail "peer '$p' (PERCH_PEERS) did not resolve within ${wait_s}s: is the coordinator's service up?"
      sleep 1
    done
  done
fi

# Remember what each named peer resolved to now, for peer-check.sh (liveness probe).
if [ "$role" = worker ] && [ -n "${PERCH_PEERS:-}" ]; then
  run_dir=${PERCH_RUN_DIR:-/tmp/perch}
  mkdir -p "$run_dir"
  : >"$run_dir/peers.resolved"
  peer_list=${PERCH_PEERS:-}
  for p in ${peer_list//,/ }; do
    addr=$(getent hosts "$p" | awk '{print $1; exit}') || addr=""
    [ -n "$addr" ] && echo "$p $addr" >>"$run_dir/peers.resolved"
  done
fi

log_flag=()
[ "${PERCH_LOG_JSON:-0}" = 1 ] && log_flag=(--log-json)

case "$role" in
  coordinator)
    db=${PERCH_DB:-/var/lib/perch/perch.sqlite}
    mkdir -p "$(dirname "$db")" || fail "cannot create the directory of PERCH_DB=$db"
    bin=$(find_bin perch-coordinator)
    api=()
    api_port=${PERCH_API_PORT:-0}
    [[ "$api_port" =~ ^[0-9]+$ ]] && [ "$api_port" -le 65535 ] ||
      fail "PERCH_API_PORT='$api_port' must be a TCP port (0: no API)"
    [ "$api_port" != 0 ] && api=(--api-port "$api_port"
      --api-address "${PERCH_API_ADDRESS:-127.0.0.1}" --api-token-file "$db.api-token")
    exec "$bin" --db "$db" --dds-config "$PERCH_DDS_CONFIG" \
      --domain "$domain" --metrics-port "${PERCH_METRICS_PORT:-9464}" \
      --metrics-address "${PERCH_METRICS_ADDRESS:-0.0.0.0}" "${api[@]+"${api[@]}"}" \
      "${log_flag[@]+"${log_flag[@]}"}" "$@"
    ;;
  worker)
    args=(--dds-config "$PERCH_DDS_CONFIG" --domain "$domain"
          --name "${PERCH_WORKER_NAME:-${HOSTNAME:-worker}}")
    [ -n "${PERCH_THREADS:-}" ] && args+=(--threads "$PERCH_THREADS")
    bin=$(find_bin perch-worker)
    exec "$bin" "${args[@]}" "${log_flag[@]+"${log_flag[@]}"}" "$@"
    ;;
  command)
    # A client or tool: perch, perch-coordinator --backup, a shell. Perch binaries are
    # looked up like the service's; the DDS settings are in the environment.
    cmd=$1; shift
    case "$cmd" in perch | perch-coordinator | perch-worker) cmd=$(find_bin "$cmd") ;; esac
    exec "$cmd" "$@"
    ;;
esac

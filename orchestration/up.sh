#!/usr/bin/env bash
# Starts the uavmp stack on this host: the coordinator (front door on tcp/127.0.0.1:7447)
# and N gpm-workers. Logs and pid files go to one folder; prints readiness.
#   orchestration/up.sh [--workers N] [--run-dir DIR] [--build]
# Stop it with orchestration/down.sh [--run-dir DIR].
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
workers=2
run_dir="$here/run"
build=0
while [ $# -gt 0 ]; do
  case "$1" in
    --workers) workers="$2"; shift 2 ;;
    --run-dir) run_dir="$2"; shift 2 ;;
    --build) build=1; shift ;;
    -h|--help) sed -n 2,6p "$0"; exit 0 ;;
    *) echo "up.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
case "$workers" in ''|*[!0-9]*) echo "up.sh: --workers needs a number" >&2; exit 2 ;; esac
bin="${UAVMP_BIN_DIR:-$root/target/release}"
if [ "$build" = 1 ] || [ ! -x "$bin/coordinator" ] || [ ! -x "$bin/gpm-worker" ]; then
  (cd "$root" && cargo build --release -p uavmp-coordinator -p uavmp-gpm-worker -p uavmp-cli)
fi
mkdir -p "$run_dir/logs" "$run_dir/pids"
for f in "$run_dir"/pids/*.pid; do
  [ -e "$f" ] || continue
  if kill -0 "$(cat "$f")" 2>/dev/null; then
    echo "up.sh: the stack already runs ($f); orchestration/down.sh first" >&2; exit 1
  fi
  rm -f "$f"
done

wait_for() { # file needle seconds
  local i=0
  while [ $i -lt $(($3 * 10)) ]; do
    grep -q "$2" "$1" 2>/dev/null && return 0
    sleep 0.1; i=$((i + 1))
  done
  return 1
}

log="$run_dir/logs/coordinator.log"
: > "$log"
nohup "$bin/coordinator" --zenoh-config "$here/zenoh/local.json5" \
  --state-dir "$run_dir/state" >> "$log" 2>&1 &
echo $! > "$run_dir/pids/coordinator.pid"
if ! wait_for "$log" "coordinator ready" 60; then
  echo "up.sh: the coordinator did not start; see $log" >&2; tail -5 "$log" >&2; exit 1
fi
echo "coordinator ready (pid $(cat "$run_dir/pids/coordinator.pid")), front door tcp/127.0.0.1:7447"
for k in $(seq 1 "$workers"); do
  id="local-$k"
  nohup "$bin/gpm-worker" --zenoh-config "$here/zenoh/local-client.json5" --id "$id" \
    > "$run_dir/logs/worker-$id.log" 2>&1 &
  echo $! > "$run_dir/pids/worker-$id.pid"
done
for k in $(seq 1 "$workers"); do
  if wait_for "$log" "worker local-$k is up" 60; then
    echo "worker local-$k ready (pid $(cat "$run_dir/pids/worker-local-$k.pid"))"
  else
    echo "up.sh: worker local-$k did not join; see $run_dir/logs/worker-local-$k.log" >&2; exit 1
  fi
done
echo "stack ready: $workers workers; logs in $run_dir/logs; try: uavmp submit missions/paper-3uav-5tgt.json --wait"

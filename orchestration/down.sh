#!/usr/bin/env bash
# Stops the stack that orchestration/up.sh started: workers and stage processes first, then
# the coordinator
# (SIGTERM, SIGKILL after 5 s), by the pids in its run folder. Missions stay in the store.
#   orchestration/down.sh [--run-dir DIR]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
run_dir="$here/run"
while [ $# -gt 0 ]; do
  case "$1" in
    --run-dir) run_dir="$2"; shift 2 ;;
    *) echo "down.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
stop() { # pidfile
  local f="$1" pid
  pid="$(cat "$f")"
  if kill -0 "$pid" 2>/dev/null; then
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null || true
    echo "stopped $(basename "$f" .pid) (pid $pid)"
  fi
  rm -f "$f"
}
shopt -s nullglob
for f in "$run_dir"/pids/worker-*.pid "$run_dir"/pids/edge-cost.pid "$run_dir"/pids/assigner.pid; do
  stop "$f"
done
[ -e "$run_dir/pids/coordinator.pid" ] && stop "$run_dir/pids/coordinator.pid"
echo "stack stopped"

#!/usr/bin/env bash
# The README's main command: set-up (idempotent), start the planner node with config/segman.yaml,
# plan a built-in scene through its service, record the bag, draw the plan, stop the node.
# Usage: tools/demo.sh [SCENE] (default: corner). Outputs land in out/demo/ and bags/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/tools/env.sh"   # localhost-only DDS, a domain id of this run's own
bash "$ROOT/tools/setup.sh"
cd "$ROOT"
SCENE="${1:-corner}"
OUT="$ROOT/out/demo"
mkdir -p "$OUT"
LOG="$OUT/node.log"

.venv/bin/segman_planner --ros-args --params-file config/segman.yaml -p record:=true \
  -p bag_dir:="$OUT/bags" > "$LOG" 2>&1 &
NODE_PID=$!
# Stop the node we started (by its PID) however this script ends. rmw_fastrtps always adds its
# shared-memory transport under the localhost discovery range; a node that stops in order removes
# its files in /dev/shm, one that had to be ended hard does not: so note the node's files first and
# remove, once it has ended, those nobody holds any more (its own only; segman_ros/ros_env.py).
stop_node() {
  local shm
  shm="$(python3 segman_ros/ros_env.py --shm-of "$NODE_PID" 2>/dev/null || true)"
  kill -INT "$NODE_PID" 2>/dev/null
  wait "$NODE_PID" 2>/dev/null || true
  # shellcheck disable=SC2086  # one name per word
  [ -z "$shm" ] || python3 segman_ros/ros_env.py --remove-unused-shm $shm || true
}
trap stop_node EXIT

.venv/bin/segman call "$SCENE" --wait 60 --out "$OUT"
echo "[demo] node log: $LOG"

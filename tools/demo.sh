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
# Stop the node we started (by its PID) however this script ends, then remove the Fast DDS
# shared-memory segments that ended processes leave in /dev/shm (rmw_fastrtps always adds its
# shared-memory transport under the localhost discovery range).
trap 'kill -INT "$NODE_PID" 2>/dev/null; wait "$NODE_PID" 2>/dev/null || true; .venv/bin/fastdds shm clean >/dev/null 2>&1 || true' EXIT

.venv/bin/segman call "$SCENE" --wait 60 --out "$OUT"
echo "[demo] node log: $LOG"

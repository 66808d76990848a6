#!/bin/bash
# Start the node N times from a plain shell script (background jobs: SIGINT starts ignored, as in
# any non-interactive script) and interrupt it; print one line per run: "run I SIGNALS rc=RC dt=S"
# or "run I SIGNALS HUNG". Used by test/test_node_shutdown.py. Usage: shell_interrupts.sh N OUT_DIR
set -u
N=$1; OUT=$2
PY=${PYTHON:-python3}
patterns=("INT" "INT INT" "TERM" "TERM TERM" "INT TERM")
for i in $(seq 1 "$N"); do
  log="$OUT/node_$i.log"
  "$PY" -m segman_ros.ros.node --ros-args --params-file config/segman.yaml -p record:=false \
      -p "bag_dir:=$OUT/bags" > "$log" 2>&1 &
  pid=$!
  for _ in $(seq 1 600); do grep -q " ready: " "$log" && break; sleep 0.05; done
  sigs=${patterns[$(( (i - 1) % ${#patterns[@]} ))]}
  t0=$(date +%s%N)
  for s in $sigs; do kill -"$s" "$pid" 2>/dev/null; sleep 0.05; done
  done_=0
  for _ in $(seq 1 40); do
    if ! kill -0 "$pid" 2>/dev/null; then done_=1; break; fi
    sleep 0.05
  done
  t1=$(date +%s%N)
  if [ "$done_" = 0 ]; then
    echo "run $i ${sigs// /+} HUNG"
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  else
    wait "$pid"; rc=$?
    echo "run $i ${sigs// /+} rc=$rc dt=$(( (t1 - t0) / 1000000 ))ms"
  fi
done

#!/usr/bin/env bash
# The main-job demo: start the cov_accel node (rtl backend when fpga_sim.Coprocessor
# imports, else golden), send it a few realistic feature initialisations with the
# demo client (each answer checked against block_augment / conventional_augment),
# then a short monocular SLAM sequence (cov_accel_slam_demo: simulated camera,
# inverse-depth initialisation, each answer checked against the client's own J P J'),
# stop the node with SIGINT and check that it exited cleanly.
#
#   bash scripts/demo.sh            # output in a fresh /tmp/cov_accel_demo.XXXXXX
#   COV_ACCEL_DEMO_DIR=out bash scripts/demo.sh
#   COV_ACCEL_BACKEND=golden bash scripts/demo.sh
#
# Exits non-zero on any failure; the node is stopped on every exit path.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

bash scripts/setup.sh
# shellcheck source=env.sh
source scripts/env.sh
export ROS_DOMAIN_ID="${COV_ACCEL_DEMO_DOMAIN:-79}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset ROS_STATIC_PEERS

say() { printf '[demo] %s\n' "$*"; }

OUT="${COV_ACCEL_DEMO_DIR:-$(mktemp -d /tmp/cov_accel_demo.XXXXXX)}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
NODE_LOG="$OUT/node.log"
TIMING_LOG="$OUT/cov_accel_timing_$(date +%Y%m%d-%H%M%S).mcap"

if [ -n "${COV_ACCEL_BACKEND:-}" ]; then
  BACKEND="$COV_ACCEL_BACKEND"
  say "backend: $BACKEND (from COV_ACCEL_BACKEND)"
elif python -c "from fpga_sim import Coprocessor" 2>/dev/null; then
  BACKEND=rtl
  say "backend: rtl (fpga_sim.Coprocessor imports: the Verilator simulation)"
else
  BACKEND=golden
  say "backend: golden (fpga_sim.Coprocessor does not import yet: the bit-exact numpy model)"
fi

NODE_PID=""
descendants() {  # all descendants of $1, deepest last
  local child
  for child in $(pgrep -P "$1" 2>/dev/null || true); do
    echo "$child"
    descendants "$child"
  done
}
stop_node() {
  [ -n "$NODE_PID" ] || return 0
  if kill -0 "$NODE_PID" 2>/dev/null; then
    local kids
    kill -INT "$NODE_PID" 2>/dev/null || true  # the node ends its own children
    for _ in $(seq 100); do
      kill -0 "$NODE_PID" 2>/dev/null || break
      sleep 0.1
    done
    if kill -0 "$NODE_PID" 2>/dev/null; then
      say "node $NODE_PID ignored SIGINT for 10 s: killing it and its children"
      kids="$(descendants "$NODE_PID")"
      kill -KILL "$NODE_PID" 2>/dev/null || true
      for kid in $kids; do kill -KILL "$kid" 2>/dev/null || true; done
    fi
  fi
  wait "$NODE_PID" 2>/dev/null || true
  NODE_PID=""
}
trap 'status=$?; stop_node; exit $status' EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

say "starting cov_accel_node (log: $NODE_LOG)"
cov_accel_node --ros-args -p backend:="$BACKEND" -p timing_log:="$TIMING_LOG" \
  > "$NODE_LOG" 2>&1 &
NODE_PID=$!

WAIT_S="${COV_ACCEL_DEMO_WAIT_S:-900}"  # the first rtl start builds the Verilator model
say "waiting for /cov_accel/compute_covariance (up to $WAIT_S s)"
deadline=$((SECONDS + WAIT_S))
until grep -q "serving /cov_accel/compute_covariance" "$NODE_LOG"; do
  if ! kill -0 "$NODE_PID" 2>/dev/null; then
    wait "$NODE_PID" && rc=0 || rc=$?
    NODE_PID=""
    say "the node exited with status $rc before offering its service:"
    tail -n 30 "$NODE_LOG"
    exit 1
  fi
  if [ "$SECONDS" -ge "$deadline" ]; then
    say "the service did not come up in $WAIT_S s:"
    tail -n 30 "$NODE_LOG"
    exit 1
  fi
  sleep 0.5
done

say "running the demo client"
demo_status=0
cov_accel_demo_client --wait 60 || demo_status=$?

SLAM_FRAMES="${COV_ACCEL_DEMO_FRAMES:-50}"
say "running the SLAM client for $SLAM_FRAMES frames against the node"
slam_status=0
cov_accel_slam_demo --node connect --frames "$SLAM_FRAMES" || slam_status=$?

say "stopping the node with SIGINT"
kids="$(descendants "$NODE_PID")"
kill -INT "$NODE_PID"
node_status=""
for _ in $(seq 300); do
  if ! kill -0 "$NODE_PID" 2>/dev/null; then
    wait "$NODE_PID" && node_status=0 || node_status=$?
    NODE_PID=""
    break
  fi
  sleep 0.1
done
if [ -z "$node_status" ]; then
  say "the node did not exit within 30 s of SIGINT"
  exit 1
fi
left=""
for kid in $kids; do
  if kill -0 "$kid" 2>/dev/null; then left="$left $kid"; fi
done
if [ -n "$left" ]; then
  say "child processes of the node survived it:$left"
  exit 1
fi
tail -n 1 "$NODE_LOG"
if [ "$node_status" -ne 0 ]; then
  say "the node exited with status $node_status"
  exit 1
fi
python -m cov_accel_node.timing_log "$TIMING_LOG"
say "timing log: $TIMING_LOG (read it: python -m cov_accel_node.timing_log $TIMING_LOG)"
if [ "$demo_status" -ne 0 ]; then
  say "the demo client failed (status $demo_status)"
  exit 1
fi
if [ "$slam_status" -ne 0 ]; then
  say "the SLAM client failed (status $slam_status)"
  exit 1
fi
say "demo passed (backend $BACKEND)"

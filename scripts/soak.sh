#!/usr/bin/env bash
# The soak run of the reliability tests: a SLAM client at 30 Hz against the rtl node,
# memory and file descriptors of the node and the simulator sampled and printed.
#   bash scripts/soak.sh               30 minutes
#   bash scripts/soak.sh --minutes 5   shorter
# (also part of `bash scripts/test.sh --slow`, at 30 minutes)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
minutes=30
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --minutes=*) minutes="${1#--minutes=}"; shift ;;
    -h|--help) sed -n 2,6p "$0"; exit 0 ;;
    *) echo "soak.sh: unknown argument $1 (use --minutes M)" >&2; exit 2 ;;
  esac
done
bash scripts/setup.sh
# shellcheck source=env.sh
source scripts/env.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export COV_ACCEL_SOAK_MINUTES="$minutes"
python -m pytest -m slow -s -q tests/reliability/test_rel_soak.py

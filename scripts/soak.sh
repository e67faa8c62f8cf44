#!/usr/bin/env bash
# The soak run of the reliability tests: a SLAM client at 30 Hz against the rtl node,
# memory and file descriptors of the node and the simulator sampled and printed.
#   bash scripts/soak.sh               30 minutes
#   bash scripts/soak.sh --minutes 5   shorter
#   bash scripts/soak.sh --domain 187  on ROS domain 187 (150..230; default 85)
#   bash scripts/soak.sh --rate 30     the SLAM frame rate asked, Hz (default 30)
# (also part of `bash scripts/test.sh --slow`, at 30 minutes)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
minutes=30
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="$2"; shift 2 ;;
    --minutes=*) minutes="${1#--minutes=}"; shift ;;
    --domain) export COV_ACCEL_SOAK_DOMAIN_ID="$2"; shift 2 ;;
    --domain=*) export COV_ACCEL_SOAK_DOMAIN_ID="${1#--domain=}"; shift ;;
    --rate) export COV_ACCEL_SOAK_RATE="$2"; shift 2 ;;
    --rate=*) export COV_ACCEL_SOAK_RATE="${1#--rate=}"; shift ;;
    -h|--help) sed -n 2,8p "$0"; exit 0 ;;
    *) echo "soak.sh: unknown argument $1 (use --minutes M, --domain D, --rate R)" >&2
       exit 2 ;;
  esac
done
bash scripts/setup.sh
# shellcheck source=env.sh
source scripts/env.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export COV_ACCEL_SOAK_MINUTES="$minutes"
python -m pytest -m slow -s -q tests/reliability/test_rel_soak.py

#!/usr/bin/env bash
# The test command: set-up (idempotent), linters (ruff, lint-imports, verilator), then
# the test suite.
#   bash scripts/test.sh           what CI runs (no slow tests)
#   bash scripts/test.sh --slow    the slow runs only (soak, n = 64 RTL jobs, ...)
# Extra arguments after the flag go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

bash scripts/setup.sh
# shellcheck source=env.sh
source scripts/env.sh
# DDS stays on loopback; tests that start nodes pick their own domain ids.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-91}"

marker="not slow"
if [ "${1:-}" = "--slow" ]; then
  marker="slow"
  shift
fi

echo "== ruff"
ruff check .
echo "== lint-imports (the import rules in .importlinter)"
lint-imports
echo "== verilator --lint-only -Wall"
bash scripts/lint_rtl.sh
echo "== pytest -m \"$marker\""
# pytest exits 5 when it collected no test: that fails this script too.
python -m pytest -m "$marker" "$@"

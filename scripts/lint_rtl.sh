#!/usr/bin/env bash
# verilator --lint-only -Wall on every synthesizable module in rtl/, each as
# the top with all of rtl/ visible, in its default configuration. The RTL
# tests lint the other configurations (LANES, binary32) themselves.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT/rtl"
shopt -s nullglob
sources=(*.v)
if [ ${#sources[@]} -eq 0 ]; then
  echo "no RTL yet"
  exit 0
fi
for file in "${sources[@]}"; do
  module="${file%.v}"
  verilator --lint-only -Wall -I. --top-module "$module" "${sources[@]}"
  echo "lint clean: $module"
done

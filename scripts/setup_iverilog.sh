#!/usr/bin/env bash
# Installs Icarus Verilog (the 4-state simulator of tests/rtl/test_engine_xprop_icarus.py)
# from the distribution's packages if `iverilog` is not on PATH. There are no Python
# wheels of Icarus, so this is the one tool of the project that comes from apt.
#   bash scripts/setup_iverilog.sh        idempotent; needs root (or sudo) only to install
set -euo pipefail

if command -v iverilog >/dev/null 2>&1 && command -v vvp >/dev/null 2>&1; then
  echo "[setup_iverilog] $(iverilog -V 2>&1 | head -n 1)"
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "[setup_iverilog] error: iverilog is not installed and apt-get is not available;" \
       "install Icarus Verilog (>= 11) with this system's package manager" >&2
  exit 1
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if ! command -v sudo >/dev/null 2>&1; then
    echo "[setup_iverilog] error: installing iverilog needs root (run as root or install sudo)" >&2
    exit 1
  fi
  SUDO="sudo"
fi
echo "[setup_iverilog] installing iverilog with apt-get"
if ! $SUDO apt-get install -y -qq iverilog >/dev/null; then
  # a fresh machine may not have the package lists yet
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq iverilog >/dev/null
fi
if ! command -v iverilog >/dev/null 2>&1; then
  echo "[setup_iverilog] error: apt-get finished but iverilog is still not on PATH" >&2
  exit 1
fi
echo "[setup_iverilog] $(iverilog -V 2>&1 | head -n 1)"

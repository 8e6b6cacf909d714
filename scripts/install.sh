#!/usr/bin/env bash
# Install what qaccel needs on a fresh Debian/Ubuntu machine: the external EDA
# tools from Debian, then qaccel itself (editable) with its test extras from PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
# Icarus Verilog and Verilator (generated Verilog), OpenSTA (static timing),
# the OSU 0.18 um standard cells (area, gate-level models).
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
    iverilog verilator opensta qflow-tech-osu018 >/dev/null
python3 -m pip install -q -e '.[test]'

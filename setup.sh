#!/usr/bin/env bash
# One-shot set-up for a fresh machine: system libraries, a virtual environment in .venv,
# and the project with its dependencies (torch pinned to the CPU build on this disk).
set -euo pipefail
cd "$(dirname "$0")"
if ! ldconfig -p 2>/dev/null | grep -q libusb-1.0; then
  # open3d fails to import without libusb-1.0
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq libusb-1.0-0 >/dev/null
fi
PY=${PYTHON:-python3.11}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -m pip install -q -e ".[dev]" 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -c "import studio, calib, open3d, bpy, torch, cv2, pycolmap" \
  && echo "setup: ok (.venv ready; run .venv/bin/studio --help)"

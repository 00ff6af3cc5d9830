#!/usr/bin/env bash
# One-shot set-up for a fresh machine: system libraries, a virtual environment in .venv,
# and the project with its dependencies (torch pinned to the CPU build on this disk).
set -euo pipefail
cd "$(dirname "$0")"
APT=()
ldconfig -p 2>/dev/null | grep -q libusb-1.0 || APT+=(libusb-1.0-0)  # open3d fails to import without it
command -v chromium >/dev/null 2>&1 || APT+=(chromium)  # tests/reports/test_report_browser.py opens report.html
if [ ${#APT[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq && $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${APT[@]}" >/dev/null
fi
PY=${PYTHON:-python3.11}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -m pip install -q -e ".[dev]" 2>&1 | grep -v "^WARNING: Location" || true
.venv/bin/python -c "import studio, calib, open3d, bpy, torch, cv2, pycolmap" \
  && echo "setup: ok (.venv ready; run .venv/bin/studio --help)"

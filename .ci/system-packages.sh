#!/usr/bin/env bash
# Debian packages the tests need and pip cannot give: Xvfb (the task=watch window is opened
# on a virtual display and read back from a screenshot), Tk for a system Python without
# it, and Chromium (the MLflow UI test drives it through Playwright's Python package, which
# pip installs without a browser). Installs only what is missing; without apt-get (or root)
# it says what to install.
set -euo pipefail
PY=${PYTHON:-python3}
need=()
command -v Xvfb >/dev/null 2>&1 || need+=(xvfb)
"$PY" -c "import tkinter" >/dev/null 2>&1 || need+=(python3-tk)
command -v chromium >/dev/null 2>&1 || need+=(chromium)
[ ${#need[@]} -eq 0 ] && exit 0
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo -n"
if command -v apt-get >/dev/null 2>&1 && { [ -z "$SUDO" ] || sudo -n true 2>/dev/null; }; then
  $SUDO apt-get install -y -qq "${need[@]}" >/dev/null 2>&1 \
    || { $SUDO apt-get update -qq >/dev/null && $SUDO apt-get install -y -qq "${need[@]}" >/dev/null; }
else
  echo "system-packages: please install ${need[*]} (Debian/Ubuntu: apt-get install ${need[*]});" \
       "without them the task=watch and MLflow UI tests are skipped" >&2
fi

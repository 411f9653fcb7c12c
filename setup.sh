#!/usr/bin/env bash
# Create .venv (if missing) and install the project with its test extras.
# torch is pinned to 2.13.0: pip takes the CPU build from this machine's disk instead of
# pulling a multi-GB CUDA build. GPU users: see the README ("GPU").
set -euo pipefail
cd "$(dirname "$0")"
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
stamp=.venv/.installed-$(sha1sum pyproject.toml | cut -c1-12)
if [ ! -f "$stamp" ]; then
  .venv/bin/python -m pip install --quiet --disable-pip-version-check --upgrade pip
  .venv/bin/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
  rm -f .venv/.installed-*
  touch "$stamp"
fi

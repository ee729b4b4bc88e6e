#!/usr/bin/env bash
# Set up everything mftool needs on a fresh machine, idempotently: the system library open3d links
# (libusb-1.0), a project-local virtualenv in .venv, the pinned Python dependencies, and the model files of
# the default learned backends (scripts/fetch_models.sh, into .venv/share/mftool/models; its own stamp).
# Sourced by scripts/demo.sh and scripts/test.sh; safe to run by itself.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

PY="${PYTHON:-python3}"
if ! "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
  echo "mftool needs Python >= 3.11 (found: $("$PY" --version 2>&1)); set PYTHON=/path/to/python3.11" >&2
  exit 1
fi

if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  if [ "$(id -u)" = "0" ]; then
    echo "installing libusb-1.0-0 (needed by open3d) ..." >&2
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0) >&2
  else
    echo "open3d needs libusb-1.0; run: sudo apt-get install -y libusb-1.0-0" >&2
    exit 1
  fi
fi

if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
STAMP=".venv/.mftool-deps"
WANT="$(cat pyproject.toml constraints.txt | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
  echo "installing Python dependencies into .venv (first run takes about a minute) ..." >&2
  .venv/bin/python -m pip install -q --upgrade pip >&2
  .venv/bin/python -m pip install -q -c constraints.txt -e ".[dev]" >&2
  echo "$WANT" > "$STAMP"
fi
MFTOOL_PYTHON="$ROOT/.venv/bin/python" "$ROOT/scripts/fetch_models.sh"
export PATH="$ROOT/.venv/bin:$PATH"

#!/usr/bin/env bash
# The test command: set up (scripts/bootstrap.sh), lint, then run the whole suite.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
ruff check .
ruff format --check .
python -m pytest -q "$@"

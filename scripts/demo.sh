#!/usr/bin/env bash
# The main job on the bundled sample logs: inspect each log and write a rerun recording of it to out/.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
mkdir -p out
for log in sample_logs/*.mcap; do
  name="$(basename "$log" .mcap)"
  mftool info "$log"
  mftool view "$log" -o "out/$name.rrd"
done
echo "rerun recordings in out/; open one with: .venv/bin/rerun out/<name>.rrd"

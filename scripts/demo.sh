#!/usr/bin/env bash
# The main job on the bundled sample logs (sample_logs/, made by `mftool sim samples`):
#   for each function, run stage 1 (`mftool extract`: function plan, keypoints, function frames) on the human
#   demo and score it against the simulator's truth (`mftool eval extract`); plan the robot scene with the
#   simulator's scripted expert (the positive control, from ground truth) and check that plan in MuJoCo
#   physics; write rerun recordings of the extract log and of the checked plan to out/.
# As the transfer / align / plan stages land, they replace the expert plan here.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
mkdir -p out
for fn in pour cut scoop brush pound; do
  echo "== $fn"
  mftool info "sample_logs/${fn}_demo.mcap" | head -n 3
  mftool extract "sample_logs/${fn}_demo.mcap" -o "out/${fn}_demo.extract.mcap"
  mftool eval extract "sample_logs/${fn}_demo.mcap" "out/${fn}_demo.extract.mcap"
  mftool sim oracle "sample_logs/${fn}_scene.mcap" -o "out/${fn}_plan.mcap"
  mftool sim check "sample_logs/${fn}_scene.mcap" "out/${fn}_plan.mcap" -o "out/${fn}_checked.mcap"
  mftool view "out/${fn}_demo.extract.mcap" -o "out/${fn}_extract.rrd" > /dev/null
  mftool view "out/${fn}_checked.mcap" -o "out/${fn}_checked.rrd" > /dev/null
done
echo "rerun recordings in out/; open one with: .venv/bin/rerun out/pour_extract.rrd"

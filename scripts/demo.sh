#!/usr/bin/env bash
# The main job on the bundled sample logs (sample_logs/, made by `mftool sim samples`). For each function:
#   1. the whole method, `mftool run recipes/F.yaml`: extract the human demo, transfer its functional
#      keypoints to the scene's (novel) tool, align the function keyframe, plan the robot's trajectory and
#      grasp, and check the plan in MuJoCo physics (`mftool sim check`);
#   2. on the same scene, the simulator's expert plan from ground truth, checked the same way: the positive
#      control, what a perfect planner achieves there.
# A stage that cannot go on (no grasp found, an infeasible trajectory) is a result, like a failed check: it is
# reported and the job goes on. Rerun recordings in out/: F_demo.rrd (the demo and what extract found) and
# F_method.rrd (the scene with the transferred keypoints, the alignment and the planned trajectory, as far as
# the method got). The table at the end puts the method's and the expert's outcomes side by side.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/bootstrap.sh"
mkdir -p out
declare -A method expert
for fn in pour cut scoop brush pound; do
  echo "== $fn"
  rm -rf "out/$fn" "out/$fn.stderr"
  status=0
  mftool run "$fn" --demo "sample_logs/${fn}_demo.mcap" --scene "sample_logs/${fn}_scene.mcap" \
    -o "out/$fn" 2> "out/$fn.stderr" || status=$?
  cat "out/$fn.stderr" >&2
  [ "$status" -le 2 ] || exit "$status"  # 2: a stage reported why it stopped; anything else is a bug
  if [ -f "out/$fn/check.json" ]; then
    method[$fn]="$(python -c 'import json, sys; s = json.load(open(sys.argv[1]))["summary"]
print(("success: " if s["success"] else "failure: ") + s["reason"])' "out/$fn/check.json")"
  else
    method[$fn]="stopped: $(grep -o 'step .*' "out/$fn.stderr" | tail -n 1)"
  fi
  mftool sim oracle "sample_logs/${fn}_scene.mcap" -o "out/$fn/expert_plan.mcap" > /dev/null
  expert[$fn]="$(mftool sim check "sample_logs/${fn}_scene.mcap" "out/$fn/expert_plan.mcap" | head -n 1)"
  mftool view "out/$fn/extract.mcap" -o "out/${fn}_demo.rrd" > /dev/null
  for step in plan align transfer; do
    if [ -f "out/$fn/$step.mcap" ]; then
      mftool view "out/$fn/$step.mcap" -o "out/${fn}_method.rrd" > /dev/null
      break
    fi
  done
done
echo
echo "== outcomes on the sample scenes"
for fn in pour cut scoop brush pound; do
  echo "$fn  method: ${method[$fn]}"
  echo "$fn  expert: ${expert[$fn]}"
done
echo "rerun recordings in out/; open one with: .venv/bin/rerun out/pour_method.rrd"

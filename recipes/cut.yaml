# MimicFunc for cut: one human demo to a robot plan on a test scene, checked in physics when the scene is
# simulated. Format, caching and overrides: docs/recipes.md.
#   mftool run cut --demo sample_logs/cut_demo.mcap --scene sample_logs/cut_scene.mcap -o out/cut
function: cut
description: cut the block with the tool's edge, stroking along it
steps:
  - stage: extract        # demo -> function plan, keypoints K_H^t, function frames Pi_H^t (section 3.2)
    params:
      hand_backend: mediapipe   # used only where the demo has no /hand/keypoints
  - stage: transfer       # extract + scene -> K_R^0 on the scene's tool (section 3.3, algorithm 1)
  - stage: align          # transfer -> Pi_R^0 and the function keyframe Pi_func (section 3.3)
  - stage: plan           # align -> Pi_R^t, the grasp and a_t in the robot's base frame (section 3.4)
  - stage: check          # scene + plan -> /sim/success (simulated scenes only)
    params:
      dt_s: 0.002

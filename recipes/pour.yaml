# MimicFunc for pour: one human demo to a robot plan on a test scene, checked in physics when the scene is
# simulated. Format, caching and overrides: docs/recipes.md.
#   mftool run pour --demo sample_logs/pour_demo.mcap --scene sample_logs/pour_scene.mcap -o out/pour
function: pour
description: pour from the tool's vessel into the target container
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

# A wide, low cappuccino-style mug with a large looped handle.
name: mug_squat
role: tool
function: pour
level: instance
category: mug
default_target: bowl
mass_kg: 0.34
params:
  r: [0.045, 0.050]
  h: [0.068, 0.078]
  wall: [0.004, 0.005]
  hr: 0.006
  reach: [0.030, 0.036]
  lo: "0.25 * h"
  hi: "0.75 * h"
parts:
  - {name: body, shape: tube, material: printed_ceramic, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.85, 0.82, 0.68]}
  - {name: handle_top, shape: capsule, material: ceramic_glaze, size: [hr, "reach / 2"], pos: ["-r - reach / 2 + wall / 2", 0, hi], rpy_deg: [0, 80, 0], rgb: [0.85, 0.82, 0.68]}
  - {name: handle_bottom, shape: capsule, material: ceramic_glaze, size: [hr, "reach / 2"], pos: ["-r - reach / 2 + wall / 2", 0, lo], rpy_deg: [0, 100, 0], rgb: [0.85, 0.82, 0.68]}
  - {name: handle, shape: capsule, material: ceramic_glaze, size: [hr, "(hi - lo) / 2"], pos: ["-r - reach", 0, "h / 2"], rgb: [0.85, 0.82, 0.68]}
keypoints:
  function: {part: body, at: ["r - wall / 2", 0, h]}
  grasp: {part: handle, at: ["-r - reach - hr", 0, "h / 2"]}
handle: handle
interaction: body

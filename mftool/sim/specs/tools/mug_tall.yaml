# A tall, narrow travel-style mug with a flat (box) handle.
name: mug_tall
role: tool
function: pour
level: instance
category: mug
default_target: bowl
mass_kg: 0.30
params:
  r: [0.033, 0.036]
  h: [0.115, 0.130]
  wall: [0.0032, 0.004]
  ht: 0.004                # handle half thickness (x) and stub half height
  hw: [0.007, 0.009]       # handle half width (y)
  reach: [0.024, 0.030]
  lo: "0.18 * h"
  hi: "0.82 * h"
parts:
  - {name: body, shape: tube, material: printed_ceramic, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.2, 0.35, 0.7]}
  - {name: handle_top, shape: box, material: ceramic_glaze, size: ["reach / 2", hw, ht], pos: ["-r - reach / 2 + wall / 2", 0, hi], rgb: [0.2, 0.35, 0.7]}
  - {name: handle_bottom, shape: box, material: ceramic_glaze, size: ["reach / 2", hw, ht], pos: ["-r - reach / 2 + wall / 2", 0, lo], rgb: [0.2, 0.35, 0.7]}
  - {name: handle, shape: box, material: ceramic_glaze, size: [ht, hw, "(hi - lo) / 2 + ht"], pos: ["-r - reach + ht", 0, "h / 2"], rgb: [0.2, 0.35, 0.7]}
keypoints:
  function: {part: body, at: ["r - wall / 2", 0, h]}
  grasp: {part: handle, at: ["-r - reach", 0, "h / 2"]}
handle: handle
interaction: body

# A ceramic mug: hollow shell with a bottom, a C-shaped handle on the -x side; pours over the +x rim.
name: mug
role: tool
function: pour
level: demo
category: mug
default_target: bowl
mass_kg: 0.32
params:
  r: [0.038, 0.042]        # outer radius (m)
  h: [0.090, 0.100]        # height
  wall: [0.0035, 0.0045]
  hr: 0.0055               # handle bar radius
  reach: [0.026, 0.032]    # handle reach beyond the wall
  lo: "0.22 * h"           # handle stub heights
  hi: "0.78 * h"
parts:
  - {name: body, shape: tube, material: printed_ceramic, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.78, 0.22, 0.2]}
  - {name: handle_top, shape: capsule, material: ceramic_glaze, size: [hr, "reach / 2"], pos: ["-r - reach / 2 + wall / 2", 0, hi], rpy_deg: [0, 90, 0], rgb: [0.78, 0.22, 0.2]}
  - {name: handle_bottom, shape: capsule, material: ceramic_glaze, size: [hr, "reach / 2"], pos: ["-r - reach / 2 + wall / 2", 0, lo], rpy_deg: [0, 90, 0], rgb: [0.78, 0.22, 0.2]}
  - {name: handle, shape: capsule, material: ceramic_glaze, size: [hr, "(hi - lo) / 2"], pos: ["-r - reach", 0, "h / 2"], rgb: [0.78, 0.22, 0.2]}
keypoints:
  function: {part: body, at: ["r - wall / 2", 0, h]}
  grasp: {part: handle, at: ["-r - reach - hr", 0, "h / 2"]}
handle: handle
interaction: body

# A scrub brush: a large block with long stiff bristles and a short handle.
name: scrub_brush
role: tool
function: brush
level: instance
category: brush
default_target: plate
mass_kg: 0.16
rest_rpy_deg: [90, 0, 0]   # lies on its side
params:
  L: [0.070, 0.085]
  hw: 0.013
  ht: 0.007
  bx: [0.050, 0.058]
  by: [0.026, 0.031]
  bz: 0.009
  tz: [0.011, 0.014]
  inset: 0.003
parts:
  - {name: handle, shape: box, material: plastic, size: ["L / 2", hw, ht], pos: ["-bx - L / 2 + 0.012", 0, "bz + ht"], rgb: [0.2, 0.45, 0.25]}
  - {name: block, shape: box, material: plastic, size: [bx, by, bz], pos: [0, 0, 0], rgb: [0.2, 0.45, 0.25]}
  - {name: bristles, shape: box, material: bristles, size: ["bx - inset", "by - inset", tz], pos: [0, 0, "-bz - tz"], rgb: [0.2, 0.2, 0.2]}
keypoints:
  function: {part: bristles, at: [0, 0, "-bz - 2 * tz"]}
  grasp: {part: handle, at: ["-bx - 0.6 * L + 0.012", 0, "bz + 2 * ht"]}
handle: handle
interaction: bristles

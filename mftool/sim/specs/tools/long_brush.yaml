# A long-handled bottle/dish brush: a slender round handle and a narrow bristle block.
name: long_brush
role: tool
function: brush
level: instance
category: brush
default_target: plate
mass_kg: 0.08
rest_rpy_deg: [90, 0, 0]   # lies on its side
params:
  L: [0.200, 0.240]
  hr: 0.008
  bx: [0.024, 0.028]
  by: [0.014, 0.017]
  bz: 0.006
  tz: [0.010, 0.013]
  inset: 0.0015
parts:
  - {name: handle, shape: capsule, material: plastic, size: [hr, "L / 2 - hr"], pos: ["-bx - L / 2 + 0.012", 0, "bz + hr"], rpy_deg: [0, 90, 0], rgb: [0.85, 0.25, 0.45]}
  - {name: block, shape: box, material: plastic, size: [bx, by, bz], pos: [0, 0, 0], rgb: [0.85, 0.25, 0.45]}
  - {name: bristles, shape: box, material: bristles, size: ["bx - inset", "by - inset", tz], pos: [0, 0, "-bz - tz"], rgb: [0.97, 0.97, 0.95]}
keypoints:
  function: {part: bristles, at: [0, 0, "-bz - 2 * tz"]}
  grasp: {part: handle, at: ["-bx - 0.6 * L + 0.012", 0, "bz + 2 * hr"]}
handle: handle
interaction: bristles

# A dish brush: a flat handle into a wooden block with a bristle pad underneath; brushes with the pad's face.
name: brush
role: tool
function: brush
level: demo
category: brush
default_target: plate
mass_kg: 0.09
rest_rpy_deg: [90, 0, 0]   # lies on its side
params:
  L: [0.120, 0.140]        # handle length
  hw: 0.011
  ht: 0.006
  bx: [0.032, 0.037]       # block half extents
  by: [0.019, 0.023]
  bz: 0.006
  tz: [0.008, 0.010]       # bristle half height
  inset: 0.002             # bristle pad inset from the block edge
parts:
  - {name: handle, shape: box, material: painted_wood, size: ["L / 2", hw, ht], pos: ["-bx - L / 2 + 0.01", 0, "bz + ht"], rgb: [0.62, 0.42, 0.22]}
  - {name: block, shape: box, material: painted_wood, size: [bx, by, bz], pos: [0, 0, 0], rgb: [0.62, 0.42, 0.22]}
  - {name: bristles, shape: box, material: bristles, size: ["bx - inset", "by - inset", tz], pos: [0, 0, "-bz - tz"], rgb: [0.95, 0.9, 0.75]}
keypoints:
  function: {part: bristles, at: [0, 0, "-bz - 2 * tz"]}    # centre of the bristle face
  grasp: {part: handle, at: ["-bx - 0.6 * L + 0.01", 0, "bz + 2 * ht"]}
handle: handle
interaction: bristles

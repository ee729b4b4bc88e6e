# A hand broom: a long handle ending in a wide, thin fan of bristles that hangs below it.
name: hand_broom
role: tool
function: brush
level: category
category: broom
default_target: plate
mass_kg: 0.14
params:
  L: [0.150, 0.180]
  hr: 0.010
  sx: 0.012                # bristle holder half extents
  sy: [0.070, 0.085]
  sz: 0.010
  tx: 0.008                # bristle fan half thickness
  tz: [0.028, 0.036]       # bristle fan half height
parts:
  - {name: handle, shape: capsule, size: [hr, "L / 2 - hr"], pos: ["-sx - L / 2 + 0.005", 0, 0], rpy_deg: [0, 90, 0], rgb: [0.45, 0.3, 0.15]}
  - {name: holder, shape: box, size: [sx, sy, sz], pos: [0, 0, 0], rgb: [0.45, 0.3, 0.15]}
  - {name: bristles, shape: box, size: [tx, "sy - 0.004", tz], pos: [0, 0, "-sz - tz"], rgb: [0.85, 0.7, 0.35]}
keypoints:
  function: {part: bristles, at: [0, 0, "-sz - 2 * tz"]}
  grasp: {part: handle, at: ["-sx - 0.6 * L + 0.005", 0, hr]}
handle: handle
interaction: bristles

# A kitchen measuring scoop (about a quarter cup): a deep cylindrical cup with a straight horizontal handle at
# mid height. Small enough to drag through the dish on its side.
name: scoop
role: tool
function: scoop
level: category
category: scoop
default_target: tub
mass_kg: 0.07
rest_rpy_deg: [90, 0, 0]   # lies on its side
params:
  r: [0.025, 0.028]
  d: [0.032, 0.038]
  wall: 0.0025
  L: [0.100, 0.120]
  hw: 0.008
  ht: 0.004
parts:
  - {name: cup, shape: tube, material: plastic, size: [r, wall, "d / 2", 1], pos: [0, 0, "d / 2"], rgb: [0.95, 0.55, 0.15]}
  - {name: handle, shape: box, material: plastic, size: ["L / 2", hw, ht], pos: ["-r - L / 2 + wall", 0, "0.6 * d"], rgb: [0.95, 0.55, 0.15]}
keypoints:
  function: {part: cup, at: [0, 0, wall]}
  grasp: {part: handle, at: ["-r - 0.7 * L", 0, "0.6 * d + ht"]}
handle: handle
interaction: cup

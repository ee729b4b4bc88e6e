# A tablespoon: smaller, shallower bowl and a flatter handle than the serving spoon.
name: tablespoon
role: tool
function: scoop
level: instance
category: spoon
default_target: tub
mass_kg: 0.04
params:
  r: [0.020, 0.022]
  d: [0.012, 0.014]
  wall: 0.002
  L: [0.115, 0.130]
  hw: 0.006
  ht: 0.0018
  a: 8
  x0: "-r + 0.003"
  z0: "d - ht"
parts:
  - {name: bowl, shape: tube, material: brushed_steel, size: [r, wall, "d / 2", 1], pos: [0, 0, "d / 2"], rgb: [0.75, 0.76, 0.8]}
  - {name: handle, shape: box, material: brushed_steel, size: ["L / 2", hw, ht], pos: ["x0 - L / 2 * cos(radians(a))", 0, "z0 + L / 2 * sin(radians(a))"], rpy_deg: [0, a, 0], rgb: [0.75, 0.76, 0.8]}
keypoints:
  function: {part: bowl, at: [0, 0, wall]}
  grasp: {part: handle, at: ["x0 - 0.7 * L * cos(radians(a)) + ht * sin(radians(a))", 0, "z0 + 0.7 * L * sin(radians(a)) + ht * cos(radians(a))"]}
handle: handle
interaction: bowl

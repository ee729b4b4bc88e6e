# An Asian soup spoon: a deep bowl and a short, thick, steeply rising handle.
name: soup_spoon
role: tool
function: scoop
level: instance
category: spoon
default_target: tub
mass_kg: 0.05
params:
  r: [0.023, 0.026]
  d: [0.019, 0.022]
  wall: 0.0025
  L: [0.070, 0.085]
  hw: 0.008
  ht: 0.003
  a: 22
  x0: "-r + 0.004"
  z0: "d - ht"
parts:
  - {name: bowl, shape: tube, material: ceramic_glaze, size: [r, wall, "d / 2", 1], pos: [0, 0, "d / 2"], rgb: [0.95, 0.95, 0.93]}
  - {name: handle, shape: box, material: ceramic_glaze, size: ["L / 2", hw, ht], pos: ["x0 - L / 2 * cos(radians(a))", 0, "z0 + L / 2 * sin(radians(a))"], rpy_deg: [0, a, 0], rgb: [0.95, 0.95, 0.93]}
keypoints:
  function: {part: bowl, at: [0, 0, wall]}
  grasp: {part: handle, at: ["x0 - 0.7 * L * cos(radians(a)) + ht * sin(radians(a))", 0, "z0 + 0.7 * L * sin(radians(a)) + ht * cos(radians(a))"]}
handle: handle
interaction: bowl

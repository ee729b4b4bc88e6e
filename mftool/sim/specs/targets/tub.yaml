# A shallow round dish of diced food (beans, cubes) to scoop from: 2.6-3.2 cm deep inside, like a serving
# dish or a deep plate, so a spoon reaches its floor with the handle clearing the rim. The heap sits on
# the middle of the floor (mftool.sim.physics.SCOOP_HEAP_RADIUS_M), leaving a bare ring around it.
name: tub
role: target
function: scoop
level: target
category: tub
mass_kg: 0.4
params:
  r: [0.070, 0.076]
  h: [0.030, 0.036]
  wall: 0.004
parts:
  - {name: body, shape: tube, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.35, 0.6, 0.75]}
keypoints:
  interaction: {at: [0, 0, "(h + wall) / 2"]}   # centre of the inside volume
interaction: body

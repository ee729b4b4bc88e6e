# A round tub of particles (rice, beans) to scoop from.
name: tub
role: target
function: scoop
level: target
category: tub
mass_kg: 0.5
params:
  r: [0.080, 0.092]
  h: [0.065, 0.080]
  wall: 0.004
parts:
  - {name: body, shape: tube, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.35, 0.6, 0.75]}
keypoints:
  interaction: {at: [0, 0, "(h + wall) / 2"]}   # centre of the inside volume
interaction: body

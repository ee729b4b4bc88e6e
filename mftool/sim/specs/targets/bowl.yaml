# A small bowl (10.4-11.6 cm across) that receives the poured particles: a stream shifted 5 cm sideways
# lands on or beyond its rim.
name: bowl
role: target
function: pour
level: target
category: bowl
mass_kg: 0.45
params:
  r: [0.052, 0.058]
  h: [0.050, 0.058]
  wall: 0.004
parts:
  - {name: body, shape: tube, material: printed_ceramic, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.93, 0.92, 0.86]}
keypoints:
  interaction: {at: [0, 0, h]}     # bowl centre at rim height
interaction: body

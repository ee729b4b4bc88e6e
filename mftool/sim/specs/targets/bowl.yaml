# A serving bowl that receives the poured particles.
name: bowl
role: target
function: pour
level: target
category: bowl
mass_kg: 0.45
params:
  r: [0.070, 0.080]
  h: [0.055, 0.065]
  wall: 0.004
parts:
  - {name: body, shape: tube, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.93, 0.92, 0.86]}
keypoints:
  interaction: {at: [0, 0, h]}     # bowl centre at rim height
interaction: body

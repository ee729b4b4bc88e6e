# A flat plate with crumbs on it (the particles are the physics engineer's): brushing sweeps them aside.
name: plate
role: target
function: brush
level: target
category: plate
mass_kg: 0.6
params:
  r: [0.110, 0.125]
  hz: [0.005, 0.007]
parts:
  - {name: plate, shape: cylinder, material: ceramic_glaze, size: [r, hz], pos: [0, 0, hz], rgb: [0.96, 0.96, 0.96]}
keypoints:
  interaction: {part: plate, at: [0, 0, "2 * hz"]}   # centre of the top surface
interaction: plate

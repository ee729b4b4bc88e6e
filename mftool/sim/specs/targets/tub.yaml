# A shallow round dish of diced food (small cubes) to scoop from: 3.4-3.8 cm deep inside and 13-14 cm
# across, like a small serving dish, so a spoon tipped onto its side reaches its floor with the handle clear
# of the rim. The food lies in a mound on the middle of the floor
# (mftool.sim.physics.SCOOP_HEAP_*), leaving a bare ring around it, and a tool shifted 5 cm sideways
# meets the rim.
name: tub
role: target
function: scoop
level: target
category: tub
mass_kg: 0.4
params:
  r: [0.068, 0.072]
  h: [0.038, 0.042]
  wall: 0.004
parts:
  - {name: body, shape: tube, material: plastic, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.35, 0.6, 0.75]}
keypoints:
  interaction: {at: [0, 0, "(h + wall) / 2"]}   # centre of the inside volume
interaction: body

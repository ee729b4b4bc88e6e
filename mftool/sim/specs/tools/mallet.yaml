# A wooden mallet: a long thin handle and a big barrel head; strikes with the lower end face of the barrel.
name: mallet
role: tool
function: pound
level: category
category: mallet
default_target: nail_block
mass_kg: 0.45
rest_rpy_deg: [90, 0, 0]
params:
  L: [0.240, 0.280]
  hr: 0.011
  r: [0.030, 0.036]
  hz: [0.048, 0.058]
parts:
  - {name: handle, shape: cylinder, material: raw_wood, size: [hr, "L / 2"], pos: ["-L / 2 + 0.01", 0, 0], rpy_deg: [0, 90, 0], rgb: [0.8, 0.65, 0.42]}
  - {name: head, shape: cylinder, material: raw_wood, size: [r, hz], pos: [r, 0, 0], rgb: [0.7, 0.52, 0.3]}
keypoints:
  function: {part: head, at: [r, 0, "-hz"]}
  grasp: {part: handle, at: ["-0.7 * L", 0, hr]}
handle: handle
interaction: head

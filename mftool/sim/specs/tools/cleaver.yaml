# A meat cleaver: a tall, thick rectangular blade hanging below a round handle.
name: cleaver
role: tool
function: cut
level: category
category: cleaver
default_target: cutting_board
mass_kg: 0.55
rest_rpy_deg: [90, 0, 0]
params:
  hl: [0.105, 0.120]
  hr: 0.012
  bl: [0.165, 0.185]
  bh: [0.080, 0.095]
  bt: 0.0025
  top: 0.012               # blade top above the handle axis
parts:
  - {name: handle, shape: cylinder, material: raw_wood, size: [hr, "hl / 2"], pos: ["-hl / 2", 0, 0], rpy_deg: [0, 90, 0], rgb: [0.35, 0.2, 0.1]}
  - {name: blade, shape: box, material: brushed_steel, size: ["bl / 2", bt, "bh / 2"], pos: ["bl / 2", 0, "top - bh / 2"], rgb: [0.66, 0.67, 0.7]}
keypoints:
  function: {part: blade, at: ["bl / 2", 0, "top - bh"]}
  grasp: {part: handle, at: ["-hl / 2", 0, hr]}
handle: handle
interaction: blade

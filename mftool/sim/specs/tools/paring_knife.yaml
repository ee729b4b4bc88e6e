# A small paring knife: round (capsule) handle, short low blade.
name: paring_knife
role: tool
function: cut
level: instance
category: knife
default_target: cutting_board
mass_kg: 0.06
rest_rpy_deg: [90, 0, 0]
params:
  hl: [0.082, 0.095]
  hr: [0.0085, 0.0100]
  bl: [0.075, 0.090]
  bh: [0.015, 0.019]
  bt: 0.0008
parts:
  - {name: handle, shape: capsule, material: raw_wood, size: [hr, "hl / 2 - hr"], pos: ["-hl / 2", 0, 0], rpy_deg: [0, 90, 0], rgb: [0.55, 0.32, 0.15]}
  - {name: blade, shape: box, material: brushed_steel, size: ["bl / 2", bt, "bh / 2"], pos: ["bl / 2 - 0.004", 0, "hr * 0.6 - bh / 2"], rgb: [0.82, 0.83, 0.86]}
keypoints:
  function: {part: blade, at: ["bl / 2 - 0.004", 0, "hr * 0.6 - bh"]}
  grasp: {part: handle, at: ["-hl / 2", 0, hr]}
handle: handle
interaction: blade

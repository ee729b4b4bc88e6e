# A chef's knife: longer, taller blade than the demo knife, heavier handle.
name: chef_knife
role: tool
function: cut
level: instance
category: knife
default_target: cutting_board
mass_kg: 0.20
rest_rpy_deg: [90, 0, 0]
params:
  hl: [0.115, 0.128]
  hw: 0.011
  hh: 0.013
  bl: [0.190, 0.210]
  bh: [0.038, 0.046]
  bt: 0.0011
  bolster: 0.012
parts:
  - {name: handle, shape: box, material: black_plastic, size: ["hl / 2", hw, hh], pos: ["-hl / 2", 0, 0], rgb: [0.1, 0.1, 0.1]}
  - {name: bolster, shape: box, material: brushed_steel, size: ["bolster / 2", "hw * 0.6", "hh * 1.1"], pos: ["bolster / 2", 0, "-hh * 0.1"], rgb: [0.72, 0.72, 0.74]}
  - {name: blade, shape: box, material: brushed_steel, size: ["bl / 2", bt, "bh / 2"], pos: ["bolster + bl / 2", 0, "hh - bh / 2"], rgb: [0.84, 0.85, 0.88]}
keypoints:
  function: {part: blade, at: ["bolster + bl / 2", 0, "hh - bh"]}
  grasp: {part: handle, at: ["-hl / 2", hw, 0]}
handle: handle
interaction: blade

# A kitchen knife, ~25 cm: a handle slab and a thin blade whose edge faces -z; blade plane is x-z.
name: knife
role: tool
function: cut
level: demo
category: knife
default_target: cutting_board
mass_kg: 0.12
rest_rpy_deg: [90, 0, 0]   # lies flat on the table
params:
  hl: [0.100, 0.112]       # handle length
  hw: 0.010                # handle half width (y)
  hh: 0.011                # handle half height (z)
  bl: [0.135, 0.155]       # blade length
  bh: [0.024, 0.030]       # blade height
  bt: 0.0009               # blade half thickness
  bolster: 0.008
parts:
  - {name: handle, shape: box, material: raw_wood, size: ["hl / 2", hw, hh], pos: ["-hl / 2", 0, 0], rgb: [0.18, 0.12, 0.08]}
  - {name: bolster, shape: box, material: brushed_steel, size: ["bolster / 2", "hw * 0.7", "hh * 0.9"], pos: ["bolster / 2", 0, 0], rgb: [0.7, 0.7, 0.72]}
  - {name: blade, shape: box, material: brushed_steel, size: ["bl / 2", bt, "bh / 2"], pos: ["bolster + bl / 2", 0, "hh - bh / 2"], rgb: [0.82, 0.83, 0.86]}
keypoints:
  function: {part: blade, at: ["bolster + bl / 2", 0, "hh - bh"]}
  grasp: {part: handle, at: ["-hl / 2", 0, hh]}
handle: handle
interaction: blade

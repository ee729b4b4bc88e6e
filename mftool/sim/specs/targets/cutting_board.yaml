# A block of food (cheese, tofu) on a wooden cutting board.
name: cutting_board
role: target
function: cut
level: target
category: cutting_board
mass_kg: 0.9
params:
  bx: [0.140, 0.170]       # board half extents
  by: [0.095, 0.115]
  bz: 0.009
  kx: [0.035, 0.045]       # block half extents
  ky: [0.022, 0.030]
  kz: [0.018, 0.025]
parts:
  - {name: board, shape: box, material: raw_wood, size: [bx, by, bz], pos: [0, 0, bz], rgb: [0.72, 0.55, 0.35]}
  - {name: block, shape: box, material: sponge, size: [kx, ky, kz], pos: [0, 0, "2 * bz + kz"], rgb: [0.95, 0.85, 0.45]}
keypoints:
  interaction: {part: block, at: [0, 0, "2 * bz + 2 * kz"]}   # centre of the block's top face
interaction: block

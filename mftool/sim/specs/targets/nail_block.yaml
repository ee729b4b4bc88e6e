# A nail standing in a wooden block, head up; pounding drives it in.
name: nail_block
role: target
function: pound
level: target
category: nail_block
mass_kg: 1.2
params:
  bx: [0.055, 0.065]       # block half extents
  by: [0.040, 0.048]
  bz: [0.022, 0.028]
  nr: 0.0018               # shaft radius
  out: [0.025, 0.032]      # shaft length above the block
  inside: 0.015            # shaft length inside the block
  hr: [0.0055, 0.0065]     # head radius
  ht: 0.0012               # head half thickness
parts:
  - {name: block, shape: box, material: raw_wood, size: [bx, by, bz], pos: [0, 0, bz], rgb: [0.76, 0.6, 0.4]}
  - {name: nail_shaft, shape: cylinder, material: brushed_steel, size: [nr, "(out + inside) / 2"], pos: [0, 0, "2 * bz + (out - inside) / 2"], rgb: [0.6, 0.6, 0.63]}
  - {name: nail_head, shape: cylinder, material: brushed_steel, size: [hr, ht], pos: [0, 0, "2 * bz + out + ht"], rgb: [0.6, 0.6, 0.63]}
keypoints:
  interaction: {part: nail_head, at: [0, 0, "2 * bz + out + 2 * ht"]}   # centre of the nail head's top
interaction: nail_head

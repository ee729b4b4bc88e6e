# A pizza cutter: a thin steel wheel in a fork at the end of a round handle; cuts with the bottom of the wheel.
name: pizza_cutter
role: tool
function: cut
level: category
category: pizza_cutter
default_target: cutting_board
mass_kg: 0.15
rest_rpy_deg: [90, 0, 0]
params:
  hl: [0.100, 0.115]
  hr: [0.011, 0.013]
  wr: [0.045, 0.052]       # wheel radius
  wt: 0.0008               # wheel half thickness
  fl: "wr + 0.012"         # fork arm length
  drop: [0.020, 0.030]     # wheel axle below the handle axis
parts:
  - {name: handle, shape: capsule, material: plastic, size: [hr, "hl / 2 - hr"], pos: ["-hl / 2", 0, 0], rpy_deg: [0, 90, 0], rgb: [0.8, 0.15, 0.15]}
  - {name: fork_left, shape: box, material: brushed_steel, size: ["sqrt(fl ** 2 + drop ** 2) / 2", 0.0015, 0.005], pos: ["fl / 2", 0.004, "-drop / 2"], rpy_deg: [0, "degrees(atan2(drop, fl))", 0], rgb: [0.6, 0.6, 0.62]}
  - {name: fork_right, shape: box, material: brushed_steel, size: ["sqrt(fl ** 2 + drop ** 2) / 2", 0.0015, 0.005], pos: ["fl / 2", -0.004, "-drop / 2"], rpy_deg: [0, "degrees(atan2(drop, fl))", 0], rgb: [0.6, 0.6, 0.62]}
  - {name: wheel, shape: cylinder, material: brushed_steel, size: [wr, wt], pos: [fl, 0, "-drop"], rpy_deg: [90, 0, 0], rgb: [0.85, 0.86, 0.88]}
keypoints:
  function: {part: wheel, at: [fl, 0, "-drop - wr"]}
  grasp: {part: handle, at: ["-hl / 2", 0, hr]}
handle: handle
interaction: wheel

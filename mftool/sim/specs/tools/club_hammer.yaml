# A club (lump) hammer: a short handle and a heavy square head.
name: club_hammer
role: tool
function: pound
level: instance
category: hammer
default_target: nail_block
mass_kg: 1.1
rest_rpy_deg: [90, 0, 0]
params:
  L: [0.210, 0.250]
  hr: 0.016
  hx: [0.020, 0.023]       # head half extents
  hz: [0.042, 0.050]
parts:
  - {name: handle, shape: capsule, material: raw_wood, size: [hr, "L / 2 - hr"], pos: ["-L / 2 + 0.006", 0, 0], rpy_deg: [0, 90, 0], rgb: [0.75, 0.55, 0.3]}
  - {name: head, shape: box, material: black_plastic, size: [hx, hx, hz], pos: [hx, 0, 0], rgb: [0.2, 0.22, 0.25]}
keypoints:
  function: {part: head, at: [hx, 0, "-hz"]}
  grasp: {part: handle, at: ["-0.7 * L", 0, hr]}
handle: handle
interaction: head

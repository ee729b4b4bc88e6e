# A claw hammer, ~30 cm: a round handle, a cylindrical head whose striking face points -z, a claw curving back.
name: hammer
role: tool
function: pound
level: demo
category: hammer
default_target: nail_block
mass_kg: 0.55
rest_rpy_deg: [90, 0, 0]   # lies on its side
params:
  L: [0.280, 0.310]        # handle length
  hr: 0.013
  r: [0.014, 0.016]        # head radius
  hz: [0.021, 0.025]       # head half length
  zc: "0.012 - hz"         # head centre height (head top 12 mm above the handle axis)
parts:
  - {name: handle, shape: capsule, material: raw_wood, size: [hr, "L / 2 - hr"], pos: ["-L / 2 + 0.004", 0, 0], rpy_deg: [0, 90, 0], rgb: [0.6, 0.4, 0.2]}
  - {name: head, shape: cylinder, material: brushed_steel, size: [r, hz], pos: [r, 0, zc], rgb: [0.3, 0.3, 0.32]}
  - {name: claw, shape: box, material: brushed_steel, size: [0.024, 0.006, 0.005], pos: ["r - 0.016", 0, 0.022], rpy_deg: [0, 35, 0], rgb: [0.3, 0.3, 0.32]}
keypoints:
  function: {part: head, at: [r, 0, "zc - hz"]}       # centre of the striking face
  grasp: {part: handle, at: ["-0.7 * L", 0, hr]}
handle: handle
interaction: head

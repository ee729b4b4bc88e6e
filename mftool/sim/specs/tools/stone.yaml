# A hand stone: an elongated pebble (two fused spheres and a waist), held upright by its thick end and brought
# down on the nail with the underside of the other, as a pestle. It lies on its side on the table.
name: stone
role: tool
function: pound
level: category
category: stone
default_target: nail_block
mass_kg: 0.6
rest_rpy_deg: [90, 0, 0]
params:
  rg: [0.032, 0.037]       # grip end radius
  rf: [0.027, 0.032]       # striking end radius
  gap: [0.040, 0.050]      # distance between the two centres
parts:
  - {name: face, shape: sphere, material: stone, size: [rf], pos: [0, 0, 0], rgb: [0.5, 0.48, 0.45]}
  - {name: waist, shape: capsule, material: stone, size: ["0.85 * rf", "gap / 2"], pos: [0, 0, "gap / 2"], rgb: [0.5, 0.48, 0.45]}
  - {name: grip, shape: sphere, material: stone, size: [rg], pos: [0, 0, gap], rgb: [0.5, 0.48, 0.45]}
keypoints:
  function: {part: face, at: [0, 0, "-rf"]}          # the bottom of the striking end
  grasp: {part: grip, at: ["-0.5 * rg", 0, "gap + 0.85 * rg"]}   # on the grip end, upper back
handle: grip
interaction: face

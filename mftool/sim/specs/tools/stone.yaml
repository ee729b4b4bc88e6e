# A hand stone: an elongated pebble (two fused spheres and a waist); held at the thick end, strikes with the
# underside of the other.
name: stone
role: tool
function: pound
level: category
category: stone
default_target: nail_block
mass_kg: 0.6
params:
  rg: [0.032, 0.037]       # grip end radius
  rf: [0.027, 0.032]       # striking end radius
  gap: [0.040, 0.050]      # distance between the two centres
parts:
  - {name: grip, shape: sphere, size: [rg], pos: [0, 0, 0], rgb: [0.5, 0.48, 0.45]}
  - {name: waist, shape: capsule, size: ["0.85 * rf", "gap / 2"], pos: ["gap / 2", 0, 0], rpy_deg: [0, 90, 0], rgb: [0.5, 0.48, 0.45]}
  - {name: face, shape: sphere, size: [rf], pos: [gap, 0, 0], rgb: [0.5, 0.48, 0.45]}
keypoints:
  function: {part: face, at: [gap, 0, "-rf"]}
  grasp: {part: grip, at: ["-0.5 * rg", 0, "0.85 * rg"]}
handle: grip
interaction: face

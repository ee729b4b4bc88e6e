# A kitchen sponge: a foam block with a green scouring layer. It lies scour side up (as left to dry), so it
# is turned over to be used; a gripper takes it from behind, fingers on its long sides, and the hand's palm
# lies on its side.
name: sponge
role: tool
function: brush
level: category
category: sponge
default_target: plate
mass_kg: 0.02
rest_rpy_deg: [180, 0, 0]
grasp_approach: [1, 0, 0]
params:
  sx: [0.045, 0.055]       # half extents
  sy: [0.030, 0.036]
  fz: [0.011, 0.015]       # foam half height
  gz: 0.005                # scouring layer half height
parts:
  - {name: foam, shape: box, material: sponge, size: [sx, sy, fz], pos: [0, 0, fz], rgb: [0.98, 0.85, 0.25]}
  - {name: scour, shape: box, material: sponge, size: [sx, sy, gz], pos: [0, 0, "-gz"], rgb: [0.2, 0.55, 0.25]}
keypoints:
  function: {part: scour, at: [0, 0, "-2 * gz"]}      # centre of the scouring face
  grasp: {part: foam, at: ["-0.5 * sx", sy, fz]}      # on its side, half way to the back end
handle: foam
interaction: scour

# A kitchen sponge: a yellow foam block with a green scouring layer underneath; no handle, held from the top.
name: sponge
role: tool
function: brush
level: category
category: sponge
default_target: plate
mass_kg: 0.02
params:
  sx: [0.045, 0.055]       # half extents
  sy: [0.030, 0.036]
  fz: [0.011, 0.015]       # foam half height
  gz: 0.003                # scouring layer half height
parts:
  - {name: foam, shape: box, size: [sx, sy, fz], pos: [0, 0, fz], rgb: [0.98, 0.85, 0.25]}
  - {name: scour, shape: box, size: [sx, sy, gz], pos: [0, 0, "-gz"], rgb: [0.2, 0.55, 0.25]}
keypoints:
  function: {part: scour, at: [0, 0, "-2 * gz"]}      # centre of the scouring face
  grasp: {part: foam, at: ["-0.4 * sx", 0, "2 * fz"]}
handle: foam
interaction: scour

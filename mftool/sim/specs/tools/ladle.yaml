# A soup ladle: a deep hemispherical-ish cup and a long handle that rises vertically, then bends back.
name: ladle
role: tool
function: scoop
level: category
category: ladle
default_target: tub
mass_kg: 0.16
rest_rpy_deg: [90, 0, 0]   # lies on its side
params:
  r: [0.038, 0.044]
  d: [0.032, 0.040]
  wall: 0.0025
  hr: 0.005                # handle radius
  rise: [0.045, 0.060]     # vertical riser length
  L: [0.190, 0.220]        # main handle length
  a: 30                    # main handle rise (deg)
  xs: "-r + hr"
  zs: "d + rise"
  c: "cos(radians(a))"
  s: "sin(radians(a))"
parts:
  - {name: cup, shape: tube, material: brushed_steel, size: [r, wall, "d / 2", 1], pos: [0, 0, "d / 2"], rgb: [0.7, 0.71, 0.74]}
  - {name: riser, shape: capsule, material: brushed_steel, size: [hr, "rise / 2"], pos: [xs, 0, "d + rise / 2"], rgb: [0.7, 0.71, 0.74]}
  - {name: handle, shape: capsule, material: brushed_steel, size: [hr, "L / 2"], pos: ["xs - L / 2 * c", 0, "zs + L / 2 * s"], rpy_deg: [0, "a - 90", 0], rgb: [0.7, 0.71, 0.74]}
keypoints:
  function: {part: cup, at: [0, 0, wall]}
  grasp: {part: handle, at: ["xs - 0.75 * L * c + hr * s", 0, "zs + 0.75 * L * s + hr * c"]}
handle: handle
interaction: cup

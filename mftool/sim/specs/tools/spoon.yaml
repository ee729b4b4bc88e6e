# A serving spoon: a shallow round bowl (a shell with a bottom, so it holds particles) and a flat handle
# rising from the bowl's -x rim.
name: spoon
role: tool
function: scoop
level: demo
category: spoon
default_target: tub
mass_kg: 0.06
params:
  r: [0.026, 0.029]        # bowl radius
  d: [0.016, 0.019]        # bowl depth
  wall: 0.0025
  L: [0.150, 0.170]        # handle length
  hw: 0.007                # handle half width
  ht: 0.002                # handle half thickness
  a: 12                    # handle rise (deg)
  x0: "-r + 0.003"         # handle root on the rim
  z0: "d - ht"
parts:
  - {name: bowl, shape: tube, material: brushed_steel, size: [r, wall, "d / 2", 1], pos: [0, 0, "d / 2"], rgb: [0.8, 0.8, 0.82]}
  - {name: handle, shape: box, material: brushed_steel, size: ["L / 2", hw, ht], pos: ["x0 - L / 2 * cos(radians(a))", 0, "z0 + L / 2 * sin(radians(a))"], rpy_deg: [0, a, 0], rgb: [0.8, 0.8, 0.82]}
keypoints:
  function: {part: bowl, at: [0, 0, wall]}     # centre of the bowl's inner floor
  grasp: {part: handle, at: ["x0 - 0.7 * L * cos(radians(a)) + ht * sin(radians(a))", 0, "z0 + 0.7 * L * sin(radians(a)) + ht * cos(radians(a))"]}
handle: handle
interaction: bowl

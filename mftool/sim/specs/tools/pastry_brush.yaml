# A pastry brush: a flat bristle head in line with a round handle (no block: the bristles leave the ferrule
# along the handle), held with the handle raised so the bristle tips sweep the surface. It lies flat on the
# table.
name: pastry_brush
role: tool
function: brush
level: category
category: pastry_brush
default_target: plate
mass_kg: 0.05
rest_rpy_deg: [0, -50, 0]
params:
  a: 50                    # handle rise when held (deg)
  L: [0.140, 0.170]        # handle length
  hr: 0.006                # handle radius
  fl: 0.012                # ferrule half length
  bl: [0.018, 0.024]       # bristle half length
  bw: [0.020, 0.025]       # head half width
  bt: 0.004                # head half thickness
  c: "cos(radians(a))"
  s: "sin(radians(a))"
  xb: "-bl * c"            # head centre: its axis meets the tips' face at (0, 0, bt * c)
  zb: "bl * s + bt * c"
  xf: "-(2 * bl + fl) * c"
  zf: "(2 * bl + fl) * s + bt * c"
  xh: "-(2 * bl + 2 * fl + L / 2) * c"
  zh: "(2 * bl + 2 * fl + L / 2) * s + bt * c"
parts:
  - {name: bristles, shape: box, material: bristles, size: [bl, bw, bt], pos: [xb, 0, zb], rpy_deg: [0, a, 0], rgb: [0.93, 0.82, 0.55]}
  - {name: ferrule, shape: box, material: brushed_steel, size: [fl, "bw + 0.001", "bt + 0.002"], pos: [xf, 0, zf], rpy_deg: [0, a, 0], rgb: [0.75, 0.75, 0.78]}
  - {name: handle, shape: capsule, material: painted_wood, size: [hr, "L / 2 - hr"], pos: [xh, 0, zh], rpy_deg: [0, "a - 90", 0], rgb: [0.55, 0.35, 0.2]}
keypoints:
  function: {part: bristles, at: ["-bt * s", 0, 0]}              # the tips' lower edge, at its middle
  grasp: {part: handle, at: ["xh + 0.1 * L * c + hr * s", 0, "zh - 0.1 * L * s + hr * c"]}
handle: handle
interaction: bristles

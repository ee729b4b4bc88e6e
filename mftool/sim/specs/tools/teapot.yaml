# A teapot: a round body with its lid on, a looped handle at -x and a spout rising from a hole in the +x
# wall, so it pours through the spout only.
name: teapot
role: tool
function: pour
level: category
category: teapot
default_target: bowl
mass_kg: 0.6
params:
  r: [0.056, 0.062]        # body radius
  h: [0.090, 0.105]        # body height
  wall: 0.0035
  rs: [0.015, 0.017]       # spout outer radius (wide enough for beads to flow)
  ws: 0.0025               # spout wall
  Ls: [0.075, 0.090]       # spout length
  rise: [32, 40]           # spout angle above horizontal (deg)
  zw: "0.4 * h"            # height where the spout axis meets the body's outer wall
  c: "cos(radians(rise))"
  s: "sin(radians(rise))"
  t0: "rs * s / c"         # the spout starts this far inside the wall, so its lower lip meets the wall
  ri: "rs - ws"
  lt: 0.004                # lid half thickness
  hr: 0.0065               # handle bar radius
  reach: [0.032, 0.038]
parts:
  - {name: body, shape: tube, material: printed_ceramic, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.92, 0.9, 0.84],
     window: [0, "degrees(asin(0.9 * ri / r))", "zw - h / 2 - 0.9 * ri / c", "zw - h / 2 + 0.9 * ri / c"]}
  - {name: spout, shape: ring, material: ceramic_glaze, size: [rs, ws, "Ls / 2"], pos: ["r + (Ls / 2 - t0) * c", 0, "zw + (Ls / 2 - t0) * s"], rpy_deg: [0, "90 - rise", 0], rgb: [0.92, 0.9, 0.84]}
  - {name: lid, shape: cylinder, material: ceramic_glaze, size: ["r - 0.002", lt], pos: [0, 0, "h + lt"], rgb: [0.92, 0.9, 0.84]}
  - {name: knob, shape: sphere, material: ceramic_glaze, size: [0.009], pos: [0, 0, "h + 2 * lt + 0.006"], rgb: [0.3, 0.45, 0.7]}
  - {name: handle_top, shape: capsule, material: ceramic_glaze, size: [hr, "reach / 2"], pos: ["-r - reach / 2 + wall", 0, "0.8 * h"], rpy_deg: [0, 90, 0], rgb: [0.92, 0.9, 0.84]}
  - {name: handle_bottom, shape: capsule, material: ceramic_glaze, size: [hr, "reach / 2"], pos: ["-r - reach / 2 + wall", 0, "0.25 * h"], rpy_deg: [0, 90, 0], rgb: [0.92, 0.9, 0.84]}
  - {name: handle, shape: capsule, material: ceramic_glaze, size: [hr, "0.275 * h"], pos: ["-r - reach", 0, "0.525 * h"], rgb: [0.92, 0.9, 0.84]}
keypoints:
  # The spout tip's lower lip, where the stream leaves when the pot tilts toward +x.
  function: {part: spout, at: ["r + (Ls - t0) * c + (rs - ws / 2) * s", 0, "zw + (Ls - t0) * s - (rs - ws / 2) * c"]}
  grasp: {part: handle, at: ["-r - reach - hr", 0, "0.525 * h"]}
handle: handle
interaction: spout

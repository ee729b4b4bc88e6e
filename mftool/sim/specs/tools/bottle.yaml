# A wide-mouthed bottle: body shell with a bottom, a shoulder of four narrowing steps (each step narrower
# than a bead, so the shoulder acts as a cone and dams no beads) and a neck; held around the body, pours
# from the neck.
name: bottle
role: tool
function: pour
level: category
category: bottle
default_target: bowl
mass_kg: 0.35
params:
  r: [0.034, 0.038]        # body radius
  hb: [0.125, 0.145]       # body height
  wall: 0.003
  rn: [0.024, 0.027]       # neck outer radius (a wide mouth: beads flow freely)
  hn: [0.020, 0.026]       # neck height
  hs: 0.016                # shoulder height (four steps)
  d: "(r - rn) / 4"        # radial step of the shoulder
parts:
  - {name: body, shape: tube, material: printed_plastic, size: [r, wall, "hb / 2", 1], pos: [0, 0, "hb / 2"], rgb: [0.25, 0.55, 0.3]}
  - {name: shoulder_1, shape: ring, material: plastic, size: [r, "d + wall", "hs / 8"], pos: [0, 0, "hb + hs / 8"], rgb: [0.25, 0.55, 0.3]}
  - {name: shoulder_2, shape: ring, material: plastic, size: ["r - d", "d + wall", "hs / 8"], pos: [0, 0, "hb + 3 * hs / 8"], rgb: [0.25, 0.55, 0.3]}
  - {name: shoulder_3, shape: ring, material: plastic, size: ["r - 2 * d", "d + wall", "hs / 8"], pos: [0, 0, "hb + 5 * hs / 8"], rgb: [0.25, 0.55, 0.3]}
  - {name: shoulder_4, shape: ring, material: plastic, size: ["r - 3 * d", "d + wall", "hs / 8"], pos: [0, 0, "hb + 7 * hs / 8"], rgb: [0.25, 0.55, 0.3]}
  - {name: neck, shape: ring, material: plastic, size: [rn, wall, "hn / 2"], pos: [0, 0, "hb + hs + hn / 2"], rgb: [0.25, 0.55, 0.3]}
keypoints:
  function: {part: neck, at: ["rn - wall / 2", 0, "hb + hs + hn"]}
  grasp: {part: body, at: ["-r", 0, "0.55 * hb"]}
handle: body
interaction: neck

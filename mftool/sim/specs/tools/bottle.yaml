# A wide-mouthed bottle: body shell with a bottom, a stepped shoulder and a neck; held around the body,
# pours from the neck.
name: bottle
role: tool
function: pour
level: category
category: bottle
default_target: bowl
mass_kg: 0.35
params:
  r: [0.032, 0.036]        # body radius
  hb: [0.125, 0.145]       # body height
  wall: 0.003
  rn: [0.021, 0.024]       # neck outer radius (a wide mouth: beads flow freely)
  hn: [0.020, 0.026]       # neck height
  hs: 0.016                # shoulder height (two steps)
  rm: "(r + rn) / 2"       # outer radius of the shoulder's upper step
parts:
  - {name: body, shape: tube, size: [r, wall, "hb / 2", 1], pos: [0, 0, "hb / 2"], rgb: [0.25, 0.55, 0.3]}
  - {name: shoulder, shape: ring, size: [r, "r - rm + wall", "hs / 4"], pos: [0, 0, "hb + hs / 4"], rgb: [0.25, 0.55, 0.3]}
  - {name: shoulder_top, shape: ring, size: [rm, "rm - rn + wall", "hs / 4"], pos: [0, 0, "hb + 3 * hs / 4"], rgb: [0.25, 0.55, 0.3]}
  - {name: neck, shape: ring, size: [rn, wall, "hn / 2"], pos: [0, 0, "hb + hs + hn / 2"], rgb: [0.25, 0.55, 0.3]}
keypoints:
  function: {part: neck, at: ["rn - wall / 2", 0, "hb + hs + hn"]}
  grasp: {part: body, at: ["-r", 0, "0.55 * hb"]}
handle: body
interaction: neck

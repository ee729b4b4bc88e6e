# A bottle: body shell with a bottom, a shoulder ring and a narrow neck; held around the body, pours from the neck.
name: bottle
role: tool
function: pour
level: category
category: bottle
default_target: bowl
mass_kg: 0.35
params:
  r: [0.031, 0.036]        # body radius
  hb: [0.135, 0.160]       # body height
  wall: 0.003
  rn: [0.013, 0.016]       # neck radius
  hn: [0.030, 0.040]       # neck height
  hs: 0.012                # shoulder height
parts:
  - {name: body, shape: tube, size: [r, wall, "hb / 2", 1], pos: [0, 0, "hb / 2"], rgb: [0.25, 0.55, 0.3]}
  - {name: shoulder, shape: ring, size: [r, "r - rn + wall", "hs / 2"], pos: [0, 0, "hb + hs / 2"], rgb: [0.25, 0.55, 0.3]}
  - {name: neck, shape: ring, size: [rn, wall, "hn / 2"], pos: [0, 0, "hb + hs + hn / 2"], rgb: [0.25, 0.55, 0.3]}
keypoints:
  function: {part: neck, at: ["rn - wall / 2", 0, "hb + hs + hn"]}
  grasp: {part: body, at: ["-r", 0, "0.55 * hb"]}
handle: body
interaction: neck

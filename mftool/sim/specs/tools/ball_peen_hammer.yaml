# A ball-peen hammer: a flat face below, a ball peen above, a slimmer box-section handle.
name: ball_peen_hammer
role: tool
function: pound
level: instance
category: hammer
default_target: nail_block
mass_kg: 0.45
rest_rpy_deg: [90, 0, 0]
params:
  L: [0.290, 0.330]
  hw: 0.011
  hh: 0.014
  r: [0.013, 0.015]
  hz: [0.018, 0.022]
  pr: [0.012, 0.014]       # peen ball radius
  zc: "-0.006 - hz"
parts:
  - {name: handle, shape: box, material: rubber, size: ["L / 2", hw, hh], pos: ["-L / 2 + 0.004", 0, 0], rgb: [0.2, 0.2, 0.22]}
  - {name: head, shape: cylinder, material: brushed_steel, size: [r, hz], pos: [r, 0, zc], rgb: [0.55, 0.56, 0.58]}
  - {name: neck, shape: cylinder, material: brushed_steel, size: ["0.75 * r", 0.014], pos: [r, 0, 0], rgb: [0.55, 0.56, 0.58]}
  - {name: peen, shape: sphere, material: brushed_steel, size: [pr], pos: [r, 0, "0.014 + 0.6 * pr"], rgb: [0.55, 0.56, 0.58]}
keypoints:
  function: {part: head, at: [r, 0, "zc - hz"]}
  grasp: {part: handle, at: ["-0.7 * L", 0, hh]}
handle: handle
interaction: head

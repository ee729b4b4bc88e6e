# A glass measuring jug: wide thin-walled shell, a pouring lip on the +x rim, a tall D handle at -x.
name: measuring_cup
role: tool
function: pour
level: category
category: measuring_cup
default_target: bowl
mass_kg: 0.40
params:
  r: [0.052, 0.058]
  h: [0.100, 0.115]
  wall: 0.003
  lip: [0.011, 0.014]      # lip overhang beyond the rim
  tilt: 20                 # lip tilt upward (deg)
  ht: 0.005
  hw: 0.009
  reach: [0.030, 0.034]
  lo: "0.15 * h"
  hi: "0.92 * h"
parts:
  - {name: body, shape: tube, size: [r, wall, "h / 2", 1], pos: [0, 0, "h / 2"], rgb: [0.78, 0.86, 0.9]}
  - {name: lip, shape: box, size: ["lip / 2 + wall", 0.014, 0.0015], pos: ["r + lip / 2 - wall", 0, "h - 0.0015 + sin(radians(tilt)) * lip / 2"], rpy_deg: [0, "-tilt", 0], rgb: [0.78, 0.86, 0.9]}
  - {name: handle_top, shape: box, size: ["reach / 2", hw, ht], pos: ["-r - reach / 2 + wall / 2", 0, hi], rgb: [0.78, 0.86, 0.9]}
  - {name: handle_bottom, shape: box, size: ["reach / 2", hw, ht], pos: ["-r - reach / 2 + wall / 2", 0, lo], rgb: [0.78, 0.86, 0.9]}
  - {name: handle, shape: box, size: [ht, hw, "(hi - lo) / 2 + ht"], pos: ["-r - reach + ht", 0, "(hi + lo) / 2"], rgb: [0.78, 0.86, 0.9]}
keypoints:
  function: {part: lip, at: ["r + lip", 0, "h + sin(radians(tilt)) * lip"]}
  grasp: {part: handle, at: ["-r - reach", 0, "(hi + lo) / 2"]}
handle: handle
interaction: lip

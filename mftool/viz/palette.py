"""What the viewers share, so that rerun (``mftool view``) and Foxglove (``mftool export foxglove``) draw a log
alike: names and colours (8-bit RGB) of keypoints, axes, hand joints and verdicts."""

from __future__ import annotations

import numpy as np

#: Colours of the x, y, z axes of a pose, and of a function frame's v, u, n.
AXIS_COLORS = np.array([[230, 60, 60], [60, 190, 60], [60, 110, 230]], dtype=np.uint8)
FRAME_LABELS = ("v", "u", "n")

#: Candidate colours by verdict: valid green, rejected red.
VALID_COLOR = np.array([40, 200, 80], dtype=np.uint8)
REJECTED_COLOR = np.array([220, 50, 50], dtype=np.uint8)

#: Functional keypoints in message order, and their colours.
KEYPOINT_LABELS = ("p_func", "p_grasp", "p_center")
KEYPOINT_COLORS = np.array([[230, 60, 60], [250, 200, 40], [60, 110, 230]], dtype=np.uint8)

#: The 21 hand joints in MANO order, and the skeleton as five chains from the wrist.
HAND_JOINTS = (
    "wrist",
    *(f"{finger}_{i}" for finger in ("thumb", "index", "middle", "ring", "pinky") for i in range(1, 5)),
)
HAND_CHAINS = tuple((0, *range(1 + 4 * f, 5 + 4 * f)) for f in range(5))

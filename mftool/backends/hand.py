"""The protocol of backends of kind ``"hand"``: an estimator that finds hands in one colour image.

A hand backend is a callable object ``estimator(rgb) -> list[Hand2D]`` (``rgb``: (H, W, 3) uint8, RGB order,
not mirrored) with a ``reset()`` that forgets any state carried between frames (call it between videos).
It is made by ``mftool.backends.create("hand", name, **options)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

# MANO / MediaPipe joint order.
JOINT_NAMES = (
    "wrist",
    "thumb_1", "thumb_2", "thumb_3", "thumb_4",
    "index_1", "index_2", "index_3", "index_4",
    "middle_1", "middle_2", "middle_3", "middle_4",
    "ring_1", "ring_2", "ring_3", "ring_4",
    "pinky_1", "pinky_2", "pinky_3", "pinky_4",
)  # fmt: skip
NUM_JOINTS = 21
# Bones as (parent, child) joint indices: five chains from the wrist.
BONES = tuple((0 if j % 4 == 1 else j - 1, j) for j in range(1, NUM_JOINTS))


@dataclass(frozen=True)
class Hand2D:
    """One hand found in an image.

    pixels : (21, 2) float image coordinates [u, v] of the joints, in JOINT_NAMES order (u right, v down,
        pixel centres at integers).
    world : (21, 3) metric joint positions in metres relative to the hand's centre, axes along the camera's
        (x right, y down, z forward), as MediaPipe's world landmarks: the hand's shape, not its place.
    score : confidence in [0, 1] that this is a hand.
    handedness : "left" or "right", the person's own hand, for an image as the camera took it (not mirrored).
    """

    pixels: np.ndarray
    world: np.ndarray
    score: float
    handedness: str

    def __post_init__(self) -> None:
        px, w = np.asarray(self.pixels, dtype=float), np.asarray(self.world, dtype=float)
        if px.shape != (NUM_JOINTS, 2) or w.shape != (NUM_JOINTS, 3):
            raise ValueError(
                f"Hand2D: expected pixels (21, 2) and world (21, 3), found {px.shape}, {w.shape}"
            )
        if self.handedness not in ("left", "right"):
            raise ValueError(f"Hand2D: handedness must be 'left' or 'right', found {self.handedness!r}")
        object.__setattr__(self, "pixels", px)
        object.__setattr__(self, "world", w)
        object.__setattr__(self, "score", float(self.score))

    def to_json(self) -> dict:
        """A JSON-ready dict (for /extract/backend_answers)."""
        return {
            "pixels": np.round(self.pixels, 2).tolist(),
            "world": np.round(self.world, 5).tolist(),
            "score": round(self.score, 4),
            "handedness": self.handedness,
        }

    @classmethod
    def from_json(cls, d: dict) -> Hand2D:
        return cls(np.array(d["pixels"]), np.array(d["world"]), d["score"], d["handedness"])


class HandEstimator(Protocol):
    def __call__(self, rgb: np.ndarray) -> list[Hand2D]: ...

    def reset(self) -> None: ...

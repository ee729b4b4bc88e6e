"""Where things go in the rerun recording: frame ids to entity paths, and axes drawn as arrows."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import rerun as rr

from mftool.errors import LogError
from mftool.geometry import se3
from mftool.log import convert
from mftool.log._generated.function_frame_pb2 import FunctionFrame
from mftool.log.channels import channel_for
from mftool.viz.palette import AXIS_COLORS, FRAME_LABELS

#: Entity under which each frame id's 3-D content lives. ``world`` is the robot base frame when the log has
#: /camera/extrinsics, else the camera frame.
FRAME_ROOTS: dict[str, str] = {
    "": "world",
    "world": "world",
    "base": "world",
    "camera": "world/camera",
    "target": "world/target",
}


@dataclass
class Scene:
    """What the drawers share: the open recording, the camera pose and the length of drawn axes.

    ``T_world_from_camera`` (4, 4) is the camera pose in the world: /camera/extrinsics when the log has it,
    identity otherwise. ``path`` is the log, named in errors.
    """

    rec: rr.RecordingStream
    path: str
    axis_length_m: float
    T_world_from_camera: np.ndarray = field(default_factory=lambda: np.eye(4))

    def entity(self, topic: str, frame_id: str, *parts: str) -> str:
        """``<root of frame_id>/<topic without its leading slash>[/part...]``.

        An empty ``frame_id`` falls back to the registry's frame for ``topic`` when it names a single frame.
        """
        frame_id = frame_id or _registered_frame(topic)
        try:
            root = FRAME_ROOTS[frame_id]
        except KeyError:
            known = ", ".join(repr(k) for k in FRAME_ROOTS if k)
            raise LogError(
                self.path, f"unknown frame {frame_id!r}; expected {known}", channel=topic
            ) from None
        return "/".join((root, topic.strip("/"), *parts))

    def log_pose(self, entity: str, T: np.ndarray) -> None:
        """A pose (4, 4) as a transform with its axes drawn at ``entity``."""
        self.rec.log(entity, transform(T), rr.TransformAxes3D(self.axis_length_m))

    def log_function_frames(
        self, entity: str, frames: list[FunctionFrame], colors: np.ndarray | None = None
    ) -> None:
        """Function frames as arrows v, u, n from each origin; ``colors`` (N, 3) colours whole frames."""
        origins = np.stack([convert.from_vec3(f.origin) for f in frames])
        axes = np.stack([[convert.from_vec3(a) for a in (f.v, f.u, f.n)] for f in frames])
        labels = [name for _ in frames for name in FRAME_LABELS]
        per_axis = np.tile(AXIS_COLORS, (len(frames), 1)) if colors is None else np.repeat(colors, 3, axis=0)
        self.rec.log(
            entity,
            rr.Arrows3D(
                origins=np.repeat(origins, 3, axis=0),
                vectors=axes.reshape(-1, 3) * self.axis_length_m,
                colors=per_axis,
                labels=labels,
            ),
        )

    def log_pose_axes(self, entity: str, T: np.ndarray) -> None:
        """Several poses (N, 4, 4) at once, as x, y, z arrows (a Transform3D holds only one)."""
        T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
        origins = np.repeat(T[:, :3, 3], 3, axis=0)
        vectors = np.swapaxes(T[:, :3, :3], 1, 2).reshape(-1, 3) * self.axis_length_m
        self.rec.log(
            entity, rr.Arrows3D(origins=origins, vectors=vectors, colors=np.tile(AXIS_COLORS, (len(T), 1)))
        )


def transform(T: np.ndarray) -> rr.Transform3D:
    """A pose T_parent_from_child (4, 4) as an rr.Transform3D (quaternion x, y, z, w)."""
    pq = se3.to_pq(T)
    return rr.Transform3D(translation=pq[:3], quaternion=rr.Quaternion(xyzw=pq[3:]))


def _registered_frame(topic: str) -> str:
    try:
        registered = channel_for(topic).frame_id
    except LogError:
        return ""
    return registered if registered in FRAME_ROOTS else ""

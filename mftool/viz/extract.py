"""Drawers for what the extract stage measured: evidence curves, track quality, keyframe markers, the tool's
segmentation through the video and the frame-0 point clouds."""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from mftool.log.reader import Message
from mftool.viz.camera import IMAGE, MASK_CLASSES
from mftool.viz.frames import Scene

PLOTS = "plots"
#: Evidence fields and how they are plotted: (field, entity, scale to the plotted unit).
EVIDENCE = (
    ("hand_tool_m", "evidence/hand_tool_cm", 100.0),
    ("tool_speed_mps", "evidence/tool_speed_cm_s", 100.0),
    ("tool_target_m", "evidence/tool_target_cm", 100.0),
    ("tilt_deg", "evidence/tilt_deg", 1.0),
    ("tool_height_m", "evidence/tool_height_cm", 100.0),
)
ROLE_COLORS = np.array([[255, 160, 0], [0, 160, 255]], dtype=np.uint8)


def evidence(scene: Scene, msg: Message) -> None:
    """FunctionEvidence -> one scalar series per curve under plots/evidence (NaN values are left out)."""
    for name, entity, scale in EVIDENCE:
        value = getattr(msg.proto, name)
        if not math.isnan(value):
            scene.rec.log(f"{PLOTS}/{entity}", rr.Scalars(value * scale))


def track(scene: Scene, msg: Message) -> None:
    """ToolTrackState -> plots/track (inliers, fit residual in mm, fitness) and a warning line when bridged."""
    pb = msg.proto
    scene.rec.log(f"{PLOTS}/track/inlier_ratio", rr.Scalars(pb.inlier_ratio))
    scene.rec.log(f"{PLOTS}/track/rmse_mm", rr.Scalars(pb.rmse_m * 1000.0))
    scene.rec.log(f"{PLOTS}/track/fitness", rr.Scalars(pb.fitness))
    if pb.status == "bridged":
        scene.rec.log(
            "extract/track", rr.TextLog(f"frame {pb.frame_index}: {pb.note or 'bridged'}", level="WARN")
        )


def function_plan(scene: Scene, msg: Message) -> None:
    """FunctionPlan -> a text line at each keyframe (t_0, t_g, t_f, t_end) on the frame timeline."""
    pb = msg.proto
    for step in pb.steps:
        for name in ("t_0", "t_g", "t_f", "t_end"):
            scene.rec.reset_time()
            scene.rec.set_time("frame", sequence=getattr(step, name))
            text = f"{step.function}: {name} (confidence {step.confidence:.2f}; {pb.source})"
            scene.rec.log(msg.topic.strip("/"), rr.TextLog(text, level="INFO"))


def tool_mask(scene: Scene, msg: Message) -> None:
    """ObjectMask on /extract/tool_masks -> a segmentation image beside the first-frame masks."""
    pb = msg.proto
    pixels = np.frombuffer(pb.mask, np.uint8).reshape(pb.height, pb.width)
    scene.rec.log(
        f"{IMAGE}/extract/tool_mask",
        rr.SegmentationImage((pixels > 0).astype(np.uint8) * MASK_CLASSES["tool"]),
    )


def points(scene: Scene, msg: Message) -> None:
    """PointCloud (x, y, z, role float32) -> Points3D coloured by role: tool orange, target blue."""
    pb = msg.proto
    data = np.frombuffer(pb.data, "<f4").reshape(-1, pb.point_stride // 4)
    role = data[:, 3].astype(int).clip(0, 1)
    scene.rec.log(
        scene.entity(msg.topic, pb.frame_id), rr.Points3D(data[:, :3], colors=ROLE_COLORS[role], radii=0.002)
    )

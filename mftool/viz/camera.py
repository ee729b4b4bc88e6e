"""Drawers for the camera's channels: intrinsics, extrinsics, colour, depth, masks and the hand."""

from __future__ import annotations

import numpy as np
import rerun as rr

from mftool.log import convert
from mftool.log.reader import Message
from mftool.viz.frames import Scene
from mftool.viz.palette import HAND_CHAINS, HAND_JOINTS

CAMERA = "world/camera"
IMAGE = "world/camera/image"
MASKS = f"{IMAGE}/masks"

#: Depth encodings and their rerun ``meter`` (stored units per metre).
DEPTH_METER = {"16UC1": 1000.0, "mono16": 1000.0, "32FC1": 1.0}

#: Mask class ids by object role; roles outside the table share the "other" class.
MASK_CLASSES = {"tool": 1, "target": 2}
OTHER_CLASS = 3
MASK_ANNOTATIONS = rr.AnnotationContext(
    [
        rr.AnnotationInfo(id=0, label="background", color=(0, 0, 0, 0)),
        rr.AnnotationInfo(id=MASK_CLASSES["tool"], label="tool", color=(255, 160, 0, 255)),
        rr.AnnotationInfo(id=MASK_CLASSES["target"], label="target", color=(0, 160, 255, 255)),
        rr.AnnotationInfo(id=OTHER_CLASS, label="other", color=(200, 0, 200, 255)),
    ]
)

_MEDIA_TYPES = {"jpeg": "image/jpeg", "jpg": "image/jpeg", "png": "image/png"}


def calibration(scene: Scene, msg: Message) -> None:
    """CameraCalibration -> rr.Pinhole (OpenCV axes: x right, y down, z forward) at world/camera/image."""
    K = convert.intrinsics(msg.proto)
    scene.rec.log(
        IMAGE,
        rr.Pinhole(
            image_from_camera=K,
            resolution=[msg.proto.width, msg.proto.height],
            camera_xyz=rr.ViewCoordinates.RDF,
        ),
    )


def extrinsics(scene: Scene, msg: Message) -> None:
    """FrameTransform base -> camera: the camera's pose in the world, at world/camera."""
    scene.T_world_from_camera = convert.from_frame_transform(msg.proto)
    scene.log_pose(CAMERA, scene.T_world_from_camera)


def color_compressed(scene: Scene, msg: Message) -> None:
    """CompressedImage -> rr.EncodedImage (the JPEG/PNG bytes as they are)."""
    media_type = _MEDIA_TYPES.get(msg.proto.format.lower())
    scene.rec.log(f"{IMAGE}/color", rr.EncodedImage(contents=msg.proto.data, media_type=media_type))


def color_raw(scene: Scene, msg: Message) -> None:
    """RawImage -> rr.Image (RGB)."""
    scene.rec.log(f"{IMAGE}/color", rr.Image(convert.decode_image(msg.proto)))


def depth(scene: Scene, msg: Message) -> None:
    """RawImage 16UC1 (mm) or 32FC1 (m) -> rr.DepthImage with its metric scale."""
    meter = DEPTH_METER.get(msg.proto.encoding, 1.0)
    scene.rec.log(f"{IMAGE}/depth", rr.DepthImage(convert.decode_image(msg.proto), meter=meter))


def mask(scene: Scene, msg: Message) -> None:
    """ObjectMask -> rr.SegmentationImage at world/camera/image/masks/<role>, class id by role."""
    pb = msg.proto
    class_id = MASK_CLASSES.get(pb.role, OTHER_CLASS)
    pixels = np.frombuffer(pb.mask, dtype=np.uint8)[: pb.width * pb.height].reshape(pb.height, pb.width)
    role = pb.role or "unnamed"
    scene.rec.log(f"{MASKS}/{role}", rr.SegmentationImage((pixels > 0).astype(np.uint8) * class_id))


def hand(scene: Scene, msg: Message) -> None:
    """HandKeypoints -> labelled rr.Points3D and the skeleton in 3-D, and the joints' pixels on the image."""
    pb = msg.proto
    joints = np.array([convert.from_vec3(j) for j in pb.joints]).reshape(-1, 3)
    labels = list(HAND_JOINTS[: len(joints)])
    entity = scene.entity(msg.topic, pb.frame_id)
    scene.rec.log(entity, rr.Points3D(joints, labels=labels))
    if len(joints) == len(HAND_JOINTS):
        scene.rec.log(f"{entity}/skeleton", rr.LineStrips3D([joints[list(c)] for c in HAND_CHAINS]))
    if pb.pixels:
        pixels = np.asarray(pb.pixels, dtype=np.float32).reshape(-1, 2)
        scene.rec.log(f"{IMAGE}/hand", rr.Points2D(pixels, labels=list(HAND_JOINTS[: len(pixels)])))

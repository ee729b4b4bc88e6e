"""Conversions between numpy arrays and the protobuf messages on mftool's channels."""

from __future__ import annotations

import json
from collections.abc import Sequence

import cv2
import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.Pose_pb2 import Pose as FoxPose
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from google.protobuf.timestamp_pb2 import Timestamp

from mftool.errors import LogError
from mftool.geometry import pinhole, se3
from mftool.geometry.function_frame import FunctionFrame
from mftool.log._generated.common_pb2 import Pose, Vec3
from mftool.log._generated.extract_pb2 import BackendAnswer
from mftool.log._generated.function_frame_pb2 import FunctionFrame as FunctionFramePb
from mftool.log._generated.object_mask_pb2 import ObjectMask
from mftool.log._generated.success_pb2 import Metric
from mftool.log._generated.trajectory_pb2 import SE3Trajectory

# --- reports ------------------------------------------------------------------------------------------------


def metric(name: str, value: float, unit: str) -> Metric:
    """A SuccessReport metric: ``value`` in ``unit``."""
    return Metric(name=name, value=float(value), unit=unit)


# --- time ---------------------------------------------------------------------------------------------------


def stamp(t_ns: int) -> Timestamp:
    """Integer nanoseconds -> google.protobuf.Timestamp."""
    return Timestamp(seconds=t_ns // 1_000_000_000, nanos=t_ns % 1_000_000_000)


def stamp_ns(ts: Timestamp) -> int:
    return ts.seconds * 1_000_000_000 + ts.nanos


# --- vectors and poses --------------------------------------------------------------------------------------


def vec3(p: np.ndarray) -> Vec3:
    x, y, z = (float(c) for c in np.asarray(p, dtype=float).reshape(3))
    return Vec3(x=x, y=y, z=z)


def from_vec3(v: Vec3) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def from_function_frame(pb: FunctionFramePb) -> FunctionFrame:
    """mftool.FunctionFrame message -> geometry FunctionFrame (fields (3,))."""
    fields = (from_vec3(getattr(pb, k)) for k in ("origin", "v", "u", "n"))
    return FunctionFrame(*fields, pb.normal_source or "u x v")


def function_frame_msg(frame: FunctionFrame, t_ns: int, frame_index: int, frame_id: str) -> FunctionFramePb:
    """A geometry FunctionFrame (fields (3,)) -> mftool.FunctionFrame message."""
    return FunctionFramePb(
        timestamp=stamp(t_ns),
        frame_id=frame_id,
        frame_index=frame_index,
        origin=vec3(frame.origin),
        v=vec3(frame.v),
        u=vec3(frame.u),
        n=vec3(frame.n),
        normal_source=str(frame.normal_source),
    )


def pose(T: np.ndarray) -> Pose:
    """(4, 4) -> mftool.Pose."""
    p = se3.to_pq(T)
    pb = Pose(position=vec3(p[:3]))
    pb.orientation.x, pb.orientation.y, pb.orientation.z, pb.orientation.w = (float(c) for c in p[3:])
    return pb


def from_pose(pb: Pose | FoxPose) -> np.ndarray:
    """mftool.Pose or foxglove.Pose -> (4, 4)."""
    o, q = pb.position, pb.orientation
    return se3.from_pq(np.array([o.x, o.y, o.z, q.x, q.y, q.z, q.w]))


def fox_pose(T: np.ndarray) -> FoxPose:
    """(4, 4) -> foxglove.Pose."""
    p = se3.to_pq(T)
    out = FoxPose()
    out.position.x, out.position.y, out.position.z = (float(c) for c in p[:3])
    out.orientation.x, out.orientation.y, out.orientation.z, out.orientation.w = (float(c) for c in p[3:])
    return out


def frame_transform(T_parent_from_child: np.ndarray, parent: str, child: str, t_ns: int) -> FrameTransform:
    """A Foxglove FrameTransform: the child frame's pose in the parent frame."""
    p = se3.to_pq(T_parent_from_child)
    msg = FrameTransform(timestamp=stamp(t_ns), parent_frame_id=parent, child_frame_id=child)
    msg.translation.x, msg.translation.y, msg.translation.z = (float(c) for c in p[:3])
    msg.rotation.x, msg.rotation.y, msg.rotation.z, msg.rotation.w = (float(c) for c in p[3:])
    return msg


def from_frame_transform(msg: FrameTransform) -> np.ndarray:
    """FrameTransform -> T_parent_from_child (4, 4)."""
    t, q = msg.translation, msg.rotation
    return se3.from_pq(np.array([t.x, t.y, t.z, q.x, q.y, q.z, q.w]))


# --- point clouds -------------------------------------------------------------------------------------------

#: The fields of a tool-and-target cloud (/extract/points, /transfer/points): float32 x, y, z, role.
ROLE_FIELDS = ("x", "y", "z", "role")


def role_cloud(clouds: Sequence[np.ndarray], frame_id: str, t_ns: int) -> PointCloud:
    """Point clouds (P_i, 3) as one float32 PointCloud with fields x, y, z, role, cloud i having role i (the
    /extract/points layout: role 0 the tool, 1 the target)."""
    pts = np.concatenate([np.asarray(c, dtype=float).reshape(-1, 3) for c in clouds])
    role = np.concatenate([np.full(len(np.reshape(c, (-1, 3))), float(i)) for i, c in enumerate(clouds)])
    data = np.concatenate([pts, role[:, None]], axis=1).astype("<f4")
    f32 = PackedElementField.FLOAT32
    return PointCloud(
        timestamp=stamp(t_ns),
        frame_id=frame_id,
        pose=fox_pose(np.eye(4)),
        point_stride=16,
        fields=[PackedElementField(name=k, offset=4 * i, type=f32) for i, k in enumerate(ROLE_FIELDS)],
        data=data.tobytes(),
    )


def from_role_cloud(msg: PointCloud) -> list[np.ndarray]:
    """The clouds (P_i, 3) of a :func:`role_cloud` message, by role, in its own frame."""
    names = [f.name for f in msg.fields]
    if names != list(ROLE_FIELDS) or msg.point_stride != 16:
        raise LogError("point cloud", f"fields {names} and stride {msg.point_stride}; expected x y z role")
    data = np.frombuffer(msg.data, "<f4").reshape(-1, 4).astype(float)
    n = int(data[:, 3].max()) + 1 if len(data) else 0
    return [data[data[:, 3] == i, :3] for i in range(n)]


# --- camera -------------------------------------------------------------------------------------------------


def calibration(
    intrinsics: pinhole.Intrinsics, width: int, height: int, t_ns: int, frame_id: str = "camera"
) -> CameraCalibration:
    """A camera (or a bare K (3, 3), no distortion) -> CameraCalibration with its distortion model and D.

    A camera without distortion is written as ``plumb_bob`` with five zeros, as ROS does."""
    cam = pinhole.camera(intrinsics)
    P = np.zeros((3, 4))
    P[:, :3] = cam.K
    D = cam.D.tolist() if cam.distorted else [0.0] * 5
    return CameraCalibration(
        timestamp=stamp(t_ns),
        frame_id=frame_id,
        width=width,
        height=height,
        distortion_model=cam.model if cam.distorted else "plumb_bob",
        D=D,
        K=cam.K.reshape(-1).tolist(),
        R=np.eye(3).reshape(-1).tolist(),
        P=P.reshape(-1).tolist(),
    )


def intrinsics(msg: CameraCalibration) -> np.ndarray:
    """CameraCalibration -> K (3, 3), without the distortion (see :func:`camera`)."""
    if len(msg.K) != 9:
        raise LogError("calibration", f"expected 9 values in K, got {len(msg.K)}")
    return np.array(msg.K, dtype=float).reshape(3, 3)


def camera(msg: CameraCalibration) -> pinhole.Camera:
    """CameraCalibration -> the camera model: K and the distortion (an empty model name is ``plumb_bob``)."""
    try:
        return pinhole.Camera(
            intrinsics(msg), np.array(msg.D, dtype=float), msg.distortion_model or "plumb_bob"
        )
    except ValueError as exc:
        raise LogError("calibration", str(exc)) from None


# --- images -------------------------------------------------------------------------------------------------

_RAW_DTYPES = {
    "rgb8": (np.uint8, 3),
    "bgr8": (np.uint8, 3),
    "rgba8": (np.uint8, 4),
    "mono8": (np.uint8, 1),
    "16UC1": (np.uint16, 1),
    "mono16": (np.uint16, 1),
    "32FC1": (np.float32, 1),
}


def raw_image(img: np.ndarray, encoding: str, t_ns: int, frame_id: str = "camera") -> RawImage:
    """An (H, W) or (H, W, C) array -> RawImage with ``encoding`` (rgb8, 16UC1, 32FC1, ...)."""
    dtype, channels = _RAW_DTYPES[encoding]
    img = np.ascontiguousarray(img, dtype=dtype)
    h, w = img.shape[:2]
    return RawImage(
        timestamp=stamp(t_ns),
        frame_id=frame_id,
        width=w,
        height=h,
        encoding=encoding,
        step=w * channels * img.itemsize,
        data=img.tobytes(),
    )


def compressed_image(rgb: np.ndarray, fmt: str, t_ns: int, frame_id: str = "camera", quality: int = 90):
    """An RGB (H, W, 3) uint8 array -> CompressedImage in ``fmt`` ("jpeg" or "png")."""
    bgr = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2BGR)
    params = [cv2.IMWRITE_JPEG_QUALITY, quality] if fmt == "jpeg" else [cv2.IMWRITE_PNG_COMPRESSION, 6]
    ok, buf = cv2.imencode(".jpg" if fmt == "jpeg" else ".png", bgr, params)
    if not ok:
        raise LogError("image", f"could not encode a {fmt} image")
    return CompressedImage(timestamp=stamp(t_ns), frame_id=frame_id, format=fmt, data=buf.tobytes())


def decode_image(msg: RawImage | CompressedImage) -> np.ndarray:
    """RawImage or CompressedImage -> numpy: colour as RGB (H, W, 3) uint8, depth as (H, W) uint16/float32."""
    if isinstance(msg, CompressedImage):
        arr = cv2.imdecode(np.frombuffer(msg.data, np.uint8), cv2.IMREAD_UNCHANGED)
        if arr is None:
            raise LogError("image", f"could not decode a {msg.format or 'compressed'} image")
        if arr.ndim == 3:
            code = cv2.COLOR_BGRA2RGB if arr.shape[2] == 4 else cv2.COLOR_BGR2RGB
            arr = cv2.cvtColor(arr, code)
        return arr
    if msg.encoding not in _RAW_DTYPES:
        raise LogError("image", f"unsupported RawImage encoding {msg.encoding!r}")
    dtype, channels = _RAW_DTYPES[msg.encoding]
    row = msg.width * channels * np.dtype(dtype).itemsize
    if msg.step < row or len(msg.data) < msg.step * msg.height:
        raise LogError("image", f"RawImage data too short for {msg.width}x{msg.height} {msg.encoding}")
    buf = np.frombuffer(msg.data, np.uint8)[: msg.step * msg.height].reshape(msg.height, msg.step)[:, :row]
    arr = np.ascontiguousarray(buf).view(dtype).reshape(msg.height, msg.width, channels)
    if msg.encoding == "bgr8":
        arr = arr[..., ::-1]
    return arr[..., 0] if channels == 1 else arr


def depth_m(msg: RawImage | CompressedImage) -> np.ndarray:
    """Depth message -> (H, W) float32 metres, 0 where invalid."""
    arr = decode_image(msg)
    if arr.dtype == np.uint16:
        return arr.astype(np.float32) / 1000.0
    return np.nan_to_num(arr.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0)


# --- masks --------------------------------------------------------------------------------------------------


def first_masks(reader) -> dict[str, np.ndarray] | None:
    """The frame-0 masks of a log's /masks by role (H, W) bool, or None when the log has none (``reader``: a
    :class:`mftool.log.reader.LogReader`); LogError when a mask's size disagrees with its bytes."""
    if "/masks" not in reader.topics():
        return None
    out = {}
    for m in reader.iter_messages("/masks"):
        pb = m.proto
        if pb.frame_index != 0 or pb.role in out:
            continue
        try:
            out[pb.role] = from_mask(pb)
        except ValueError as e:
            raise LogError(reader.path, str(e), channel="/masks") from None
    return out or None


def object_mask(mask: np.ndarray, role: str, frame_index: int, t_ns: int, source: str) -> ObjectMask:
    """An ObjectMask (camera frame) of ``mask`` (H, W) bool or 0/1, for ``role`` on frame ``frame_index``."""
    h, w = mask.shape
    return ObjectMask(
        timestamp=stamp(t_ns),
        frame_id="camera",
        frame_index=frame_index,
        role=role,
        width=w,
        height=h,
        mask=np.ascontiguousarray(mask, dtype=np.uint8).tobytes(),
        source=source,
    )


def from_mask(msg) -> np.ndarray:
    """An ObjectMask's pixels (H, W) bool; ValueError when its bytes disagree with its size."""
    if len(msg.mask) != msg.width * msg.height:
        raise ValueError(f"mask {msg.role!r}: {len(msg.mask)} bytes for {msg.width}x{msg.height}")
    return np.frombuffer(msg.mask, np.uint8).reshape(msg.height, msg.width) > 0


def backend_answer(step: str, backend: str, request: object, answer: object, t_ns: int) -> BackendAnswer:
    """A learned backend's answer to one request, as recorded for replay (``*/backend_answers``): request and
    answer as JSON with sorted keys (values JSON cannot hold written as text)."""
    return BackendAnswer(
        timestamp=stamp(t_ns),
        step=step,
        backend=backend,
        request_json=json.dumps(request, sort_keys=True),
        answer_json=json.dumps(answer, sort_keys=True, default=str),
    )


def se3_trajectory(
    t_s: np.ndarray, T: np.ndarray, keyframes: dict[str, int], frame_id: str, body: str, t_ns: int
) -> SE3Trajectory:
    """An SE3Trajectory (/plan/tool_trajectory, /plan/ee_trajectory) from times (N,) s and poses (N, 4, 4),
    with the keyframe indices ``keyframes`` ["t_0", "t_g", "t_f"]."""
    msg = SE3Trajectory(timestamp=stamp(t_ns), frame_id=frame_id, body=body)
    for i, (t, Ti) in enumerate(zip(t_s, T, strict=True)):
        msg.points.add(t_s=float(t), pose=pose(Ti), frame_index=i)
    msg.keyframes.extend([keyframes["t_0"], keyframes["t_g"], keyframes["t_f"]])
    return msg

"""An align log (``mftool align``'s output shape) built from a sample scene and demo with the simulator's ground
truth, so the plan stage is tested without the transfer and align stages: the scene's own camera channels and
depth-and-mask points, the demo's true function frames and plan, K_R^0 from the scene's truth, Pi_init its
function frame and Pi_func the expert's function frame at its t_f. Tests may read /gt/; the plan may not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from mcap_protobuf.schema import build_file_descriptor_set

from mftool.geometry import se3
from mftool.geometry.function_frame import FunctionFrame
from mftool.geometry.pinhole import depth_points
from mftool.log import convert
from mftool.log._generated.alignment_pb2 import FunctionKeyframe
from mftool.log._generated.function_frame_pb2 import FunctionFrame as FunctionFramePb
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter
from mftool.perception.segment import object_cloud
from mftool.sim.oracle import oracle_plan

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def frame_pb(T: np.ndarray, index: int, t_ns: int) -> FunctionFramePb:
    """A FunctionFrame message of the pose T (4, 4) (columns v, n x v, n; u taken as -(n x v))."""
    R = T[:3, :3]
    return FunctionFramePb(
        timestamp=convert.stamp(t_ns),
        frame_id="target",
        frame_index=index,
        origin=convert.vec3(T[:3, 3]),
        v=convert.vec3(R[:, 0]),
        u=convert.vec3(-R[:, 1]),
        n=convert.vec3(R[:, 2]),
        normal_source="u x v",
    )


def _write_raw(w: LogWriter, topic: str, msg, t_ns: int) -> None:
    """Write a message on a channel the transfer stage registers (not this branch's registry)."""
    schema = build_file_descriptor_set(type(msg)).SerializeToString(deterministic=True)
    w.write_raw(
        topic, msg.DESCRIPTOR.full_name, schema, {"frame_id": "target"}, msg.SerializeToString(), t_ns
    )


def _cloud(tool: np.ndarray, target: np.ndarray, t_ns: int) -> PointCloud:
    pts = np.concatenate([tool, target])
    role = np.concatenate([np.zeros(len(tool)), np.ones(len(target))])
    data = np.concatenate([pts, role[:, None]], axis=1).astype("<f4")
    f32 = PackedElementField.FLOAT32
    return PointCloud(
        timestamp=convert.stamp(t_ns),
        frame_id="target",
        pose=convert.fox_pose(np.eye(4)),
        point_stride=16,
        fields=[
            PackedElementField(name=k, offset=4 * i, type=f32) for i, k in enumerate("x y z role".split())
        ],
        data=data.tobytes(),
    )


def scene_points(reader: LogReader, T_target_from_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The scene's tool and target points in the target frame, from depth under /masks (cleaned as extract
    cleans them)."""
    K = convert.intrinsics(reader.read("/camera/calibration")[0].proto)
    depth = convert.depth_m(reader.read("/camera/depth")[0].proto)
    out = {}
    for m in reader.read("/masks"):
        pb = m.proto
        mask = np.frombuffer(pb.mask, np.uint8).reshape(pb.height, pb.width) > 0
        out[pb.role] = se3.apply(T_target_from_cam, object_cloud(depth_points(K, depth, mask)[0]))
    return out["tool"], out["target"]


def align_log(out: Path, function: str = "pour") -> Path:
    """Write the align log of the sample ``function``'s scene and demo to ``out``."""
    scene_path, demo_path = SAMPLES / f"{function}_scene.mcap", SAMPLES / f"{function}_demo.mcap"
    with LogReader(demo_path) as r:
        frames = r.read("/gt/function_frames")
        targets = r.read("/gt/target_pose")
        fplan = r.read("/gt/function_plan")[0].proto
    with LogReader(scene_path) as r:
        scene = r.read("/gt/scene")[0].proto
        t0 = r.read("/camera/extrinsics")[0].log_time_ns
        T_base_cam = convert.from_frame_transform(r.read("/camera/extrinsics")[0].proto)
        T_base_target = convert.from_pose(r.read("/gt/target_pose")[0].proto.pose)
        kp = r.read("/gt/keypoints")[0].proto
        ff = r.read("/gt/function_frames")[0].proto
        T_target_cam = se3.inverse(T_base_target) @ T_base_cam
        tool, target = scene_points(r, T_target_cam)
        raws = [m for m in r.iter_raw() if not m.channel.topic.startswith("/gt/")]
    T_target_base = se3.inverse(T_base_target)
    expert = oracle_plan(scene)
    T_func = expert.T_target_from_func[expert.keyframes["t_f"]]
    init = FunctionFrame(*(convert.from_vec3(getattr(ff, k)) for k in ("origin", "v", "u", "n"))).transformed(
        T_target_base
    )
    step = fplan.steps[0]
    with LogWriter(out) as w:
        for raw in raws:
            w.copy(raw)
        for m, tgt in zip(frames, targets, strict=True):
            f = FunctionFrame(*(convert.from_vec3(getattr(m.proto, k)) for k in ("origin", "v", "u", "n")))
            T = se3.inverse(convert.from_pose(tgt.proto.pose)) @ f.T
            w.write(
                "/extract/function_frames", frame_pb(T, m.proto.frame_index, m.log_time_ns), m.log_time_ns
            )
        w.write("/extract/function_plan", fplan, frames[0].log_time_ns)
        q = {
            k: se3.apply(T_target_base, convert.from_vec3(getattr(kp, k)))
            for k in ("p_func", "p_grasp", "p_center")
        }
        w.write(
            "/transfer/keypoints",
            FunctionalKeypoints(
                timestamp=convert.stamp(t0),
                frame_id="target",
                frame_index=0,
                **{k: convert.vec3(v) for k, v in q.items()},
            ),
            t0,
        )
        _write_raw(w, "/transfer/points", _cloud(tool, target, t0), t0)
        _write_raw(
            w,
            "/transfer/target_frame",
            convert.frame_transform(se3.inverse(T_target_cam), "camera", "target", t0),
            t0,
        )
        key = FunctionKeyframe(
            timestamp=convert.stamp(t0),
            frame_id="target",
            pi_func=frame_pb(T_func, int(step.t_f), t0),
            pi_init=frame_pb(init.T, 0, t0),
            accepted_candidate=0,
            t_f=int(step.t_f),
        )
        w.write("/align/function_keyframe", key, t0)
    return out

"""mftool export foxglove: the typed channels copied unchanged, and derived SceneUpdate, FrameTransforms and
PosesInFrame channels that decode with the official Foxglove classes and carry the official descriptors, on an
extract log (the ground-truth extract of the sample pour) and a log of every kind (the plan's channels too)."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.descriptor import FileDescriptor
from google.protobuf.descriptor_pb2 import FileDescriptorProto, FileDescriptorSet
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from viz_logs import write_full_log

from mftool import robot
from mftool.cli.main import main
from mftool.errors import ConfigError, InputError, LogError
from mftool.eval.gt_extract import write_gt_extract
from mftool.geometry import se3
from mftool.log import convert
from mftool.log._generated.function_frame_pb2 import FunctionFrame
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter
from mftool.viz.foxglove_export import export_foxglove

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
FOXGLOVE_TYPES = {cls.DESCRIPTOR.full_name: cls for cls in (SceneUpdate, FrameTransforms, PosesInFrame)}
AXIS_M = 0.05


@pytest.fixture(scope="module")
def extract_export(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("foxglove")
    log = folder / "pour.extract.mcap"
    write_gt_extract(SAMPLES / "pour_demo.mcap", log)
    out = folder / "pour.foxglove.mcap"
    export_foxglove(log, out)
    return log, out


@pytest.fixture(scope="module")
def full_export(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("foxglove_full")
    log = folder / "full.mcap"
    write_full_log(log)
    out = folder / "full.foxglove.mcap"
    export_foxglove(log, out)
    return log, out


def _package_files(
    file: FileDescriptor, out: dict[str, FileDescriptorProto]
) -> dict[str, FileDescriptorProto]:
    """The package's .proto file of a message and every file it imports, as FileDescriptorProtos by name."""
    if file.name not in out:
        for dep in file.dependencies:
            _package_files(dep, out)
        proto = FileDescriptorProto()
        file.CopyToProto(proto)
        out[file.name] = proto
    return out


def _raw(path: Path) -> list[tuple[str, str, str, bytes, dict[str, str], int, int, bytes]]:
    """Every message as (topic, schema name, schema encoding, schema data, channel metadata, log time,
    publish time, bytes)."""
    with path.open("rb") as f:
        return [
            (c.topic, s.name, s.encoding, s.data, dict(c.metadata), m.log_time, m.publish_time, m.data)
            for s, c, m in make_reader(f).iter_messages(log_time_order=True)
        ]


def _derived(path: Path, topic: str) -> list:
    with LogReader(path) as r:
        return [m.proto for m in r.iter_messages(topic)]


@pytest.mark.parametrize("which", ["extract_export", "full_export"])
def test_derived_channels_carry_the_official_schemas_and_decode(
    which: str, request: pytest.FixtureRequest
) -> None:
    _, out = request.getfixturevalue(which)
    factory = DecoderFactory()
    derived = [r for r in _raw(out) if r[0].startswith("/foxglove/")]
    assert derived
    decoders: dict[str, Callable[[bytes], object]] = {}
    for topic, name, encoding, schema_data, metadata, _, _, data in derived:
        assert encoding == "protobuf" and name in FOXGLOVE_TYPES, topic
        assert metadata["derived_from"] == topic.removeprefix("/foxglove").removesuffix(
            "/transforms"
        ).removesuffix("/poses")
        cls = FOXGLOVE_TYPES[name]
        if name not in decoders:
            written = {f.name: f for f in FileDescriptorSet.FromString(schema_data).file}
            assert written == _package_files(cls.DESCRIPTOR.file, {}), name
            decoders[name] = factory.decoder_for("protobuf", _Schema(name, schema_data))
        message = cls.FromString(data)
        # nothing the official class does not know: re-encoding gives the same bytes
        assert message.SerializeToString(deterministic=True) == data
        # a reader with only the file's own schema decodes the same message
        from_schema = decoders[name](data)
        assert from_schema.SerializeToString(deterministic=True) == data


class _Schema:
    """The two fields of an MCAP schema record that DecoderFactory reads."""

    encoding = "protobuf"

    def __init__(self, name: str, data: bytes) -> None:
        self.name, self.data, self.id = name, data, hash(name)


@pytest.mark.parametrize("which", ["extract_export", "full_export"])
def test_every_input_message_is_copied_unchanged_in_order(which: str, request: pytest.FixtureRequest) -> None:
    log, out = request.getfixturevalue(which)
    copied = [r for r in _raw(out) if not r[0].startswith("/foxglove/")]
    assert copied == _raw(log)
    with LogReader(log) as a, LogReader(out) as b:
        prov = b.provenance()
        assert prov["stage"] == "export foxglove" and prov["params"] == {"axis_length_m": AXIS_M}
        before = a.metadata().get("mftool.provenance")
        assert prov["history"] == ([before] if before else [])


def test_extract_export_draws_keypoints_and_function_frames(extract_export: tuple[Path, Path]) -> None:
    log, out = extract_export
    with LogReader(log) as r:
        keypoints = [m.proto for m in r.iter_messages("/extract/keypoints")]
        frames = [m.proto for m in r.iter_messages("/extract/function_frames")]
        hands = [m.proto for m in r.iter_messages("/hand/keypoints")]
    scenes = _derived(out, "/foxglove/extract/keypoints")
    assert len(scenes) == len(keypoints) > 1
    for update, kp in zip(scenes, keypoints, strict=True):
        (entity,) = update.entities
        assert (entity.id, entity.frame_id, entity.frame_locked) == ("extract/keypoints", "target", True)
        centres = [convert.from_vec3(s.pose.position) for s in entity.spheres]
        expected = [convert.from_vec3(p) for p in (kp.p_func, kp.p_grasp, kp.p_center)]
        np.testing.assert_allclose(centres, expected, atol=1e-12)
        assert [t.text for t in entity.texts] == ["p_func", "p_grasp", "p_center", "v"]
        (axis,) = entity.arrows
        _assert_arrow(axis, expected[2], expected[0] - expected[2])

    scenes = _derived(out, "/foxglove/extract/function_frames")
    transforms = _derived(out, "/foxglove/extract/function_frames/transforms")
    assert len(scenes) == len(transforms) == len(frames)
    for update, tf, pb in zip(scenes, transforms, frames, strict=True):
        (entity,) = update.entities
        assert entity.frame_id == "target" and [t.text for t in entity.texts] == ["v", "u", "n"]
        origin = convert.from_vec3(pb.origin)
        for arrow, axis in zip(entity.arrows, (pb.v, pb.u, pb.n), strict=True):
            _assert_arrow(arrow, origin, convert.from_vec3(axis) * AXIS_M)
        (plane,) = entity.cubes
        T_plane = convert.from_pose(plane.pose)
        np.testing.assert_allclose(T_plane[:3, 2], convert.from_vec3(pb.n), atol=1e-9)  # its thin side is n
        assert plane.size.z < 1e-3 < plane.size.x == plane.size.y and plane.color.a < 1
        (frame,) = tf.transforms
        assert (frame.parent_frame_id, frame.child_frame_id) == ("target", "extract/function_frames")
        np.testing.assert_allclose(convert.from_frame_transform(frame), T_plane, atol=1e-9)
        assert convert.stamp_ns(frame.timestamp) == convert.stamp_ns(entity.timestamp)

    scenes = _derived(out, "/foxglove/hand/keypoints")
    assert len(scenes) == len(hands)
    (entity,) = scenes[0].entities
    assert entity.frame_id == "camera" and len(entity.spheres) == 21 and len(entity.lines) == 5
    np.testing.assert_allclose(
        convert.from_vec3(entity.spheres[8].pose.position), convert.from_vec3(hands[0].joints[8])
    )


def _assert_arrow(arrow, origin: np.ndarray, vector: np.ndarray) -> None:
    """A Foxglove arrow points along its pose's +x from its position, shaft plus head as long as the vector."""
    T = convert.from_pose(arrow.pose)
    np.testing.assert_allclose(T[:3, 3], origin, atol=1e-12)
    length = np.linalg.norm(vector)
    np.testing.assert_allclose(T[:3, 0] * length, vector, atol=1e-9)
    assert arrow.shaft_length + arrow.head_length == pytest.approx(length)


def test_plan_channels_become_paths_poses_and_a_gripper(full_export: tuple[Path, Path]) -> None:
    log, out = full_export
    with LogReader(log) as r:
        (tool,) = [m.proto for m in r.iter_messages("/plan/tool_trajectory")]
        (grasp,) = [m.proto for m in r.iter_messages("/plan/grasp")]
    (update,) = _derived(out, "/foxglove/plan/tool_trajectory")
    (poses,) = _derived(out, "/foxglove/plan/tool_trajectory/poses")
    T = np.stack([convert.from_pose(p.pose) for p in tool.points])
    (entity,) = update.entities
    (path,) = entity.lines
    np.testing.assert_allclose([convert.from_vec3(p) for p in path.points], T[:, :3, 3], atol=1e-12)
    assert len(entity.arrows) == 3 * len(tool.keyframes)
    assert poses.frame_id == "target"
    np.testing.assert_allclose([convert.from_pose(p) for p in poses.poses], T, atol=1e-9)

    (update,) = _derived(out, "/foxglove/plan/grasp")
    (entity,) = update.entities
    assert entity.frame_id == "base" and len(entity.cubes) == 3
    T_ee = convert.from_pose(grasp.ee_pose)
    fingers = [se3.inverse(T_ee) @ convert.from_pose(c.pose) for c in entity.cubes[:2]]
    # the fingers' inner faces are the grasp's width apart along the closing direction y
    gap = abs(fingers[0][1, 3] - fingers[1][1, 3]) - robot.FINGER_THICKNESS_M
    assert gap == pytest.approx(grasp.width_m)

    (update,) = _derived(out, "/foxglove/align/function_keyframe")
    assert [e.id for e in update.entities] == [
        "align/function_keyframe/pi_func",
        "align/function_keyframe/pi_init",
    ]
    (tf,) = _derived(out, "/foxglove/align/function_keyframe/transforms")
    assert [t.child_frame_id for t in tf.transforms] == [e.id for e in update.entities]
    colours = {
        e.id: e.arrows[0].color for u in _derived(out, "/foxglove/align/candidates") for e in u.entities
    }
    assert colours["align/candidates/0"].r > colours["align/candidates/0"].g  # rejected: red
    assert colours["align/candidates/1"].g > colours["align/candidates/1"].r  # valid: green


def test_kinds_foxglove_draws_itself_get_no_derived_channel(full_export: tuple[Path, Path]) -> None:
    _, out = full_export
    with LogReader(out) as r:
        derived = {t for t in r.topics() if t.startswith("/foxglove/")}
    assert derived == {
        "/foxglove/hand/keypoints",
        "/foxglove/extract/keypoints",
        "/foxglove/gt/keypoints",
        "/foxglove/transfer/keypoints",
        "/foxglove/extract/function_frames",
        "/foxglove/extract/function_frames/transforms",
        "/foxglove/align/candidates",
        "/foxglove/align/function_keyframe",
        "/foxglove/align/function_keyframe/transforms",
        "/foxglove/plan/tool_trajectory",
        "/foxglove/plan/tool_trajectory/poses",
        "/foxglove/plan/ee_trajectory",
        "/foxglove/plan/ee_trajectory/poses",
        "/foxglove/plan/grasp",
    }


def test_export_is_deterministic_and_an_export_of_an_export_derives_anew(
    full_export: tuple[Path, Path], tmp_path: Path
) -> None:
    log, out = full_export
    again = tmp_path / "again.mcap"
    export_foxglove(log, again)
    assert again.read_bytes() == out.read_bytes()
    twice = tmp_path / "twice.mcap"
    result = export_foxglove(out, twice)
    assert result.dropped == result.derived == export_foxglove(log, tmp_path / "x.mcap").derived
    strip = lambda rows: [r[:2] + r[5:] for r in rows]  # noqa: E731 (schema records differ only in order)
    assert strip(_raw(twice)) == strip(_raw(out))


def test_bad_inputs_are_one_clear_error(full_export: tuple[Path, Path], tmp_path: Path) -> None:
    log, _ = full_export
    with pytest.raises(InputError, match="overwrite the input"):
        export_foxglove(log, log)
    with pytest.raises(InputError, match="output folder does not exist"):
        export_foxglove(log, tmp_path / "missing" / "x.mcap")
    with pytest.raises(ConfigError, match="axis length"):
        export_foxglove(log, tmp_path / "x.mcap", axis_length_m=0)
    flat = tmp_path / "flat.log"
    with LogWriter(flat) as w:
        w.write("/extract/function_frames", FunctionFrame(frame_id="target", frame_index=3), 0)
    with pytest.raises(
        LogError, match=r"\[/extract/function_frames\]: cannot draw: function frame 3: v and n"
    ):
        export_foxglove(flat, tmp_path / "x.mcap")
    assert not list(tmp_path.glob("*.mcap")) and not list(tmp_path.glob(".*.tmp"))


def test_cli_exports_and_info_reads_the_result(
    full_export: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log, _ = full_export
    out = tmp_path / "cli.mcap"
    assert main(["export", "foxglove", str(log), "-o", str(out), "--axis-length", "0.1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["derived"]["/foxglove/plan/grasp"] == 1 and report["output"] == str(out)
    assert main(["info", str(out), "--json"]) == 0
    channels = {c["topic"]: c for c in json.loads(capsys.readouterr().out)["channels"]}
    assert channels["/foxglove/plan/grasp"]["schema"] == "foxglove.SceneUpdate"
    (update,) = _derived(out, "/foxglove/plan/tool_trajectory")
    assert update.entities[0].arrows[0].shaft_length + update.entities[0].arrows[
        0
    ].head_length == pytest.approx(0.1)


def test_cli_error_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mftool.cli.main",
            "export",
            "foxglove",
            str(bad),
            "-o",
            str(tmp_path / "o.mcap"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode != 0 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert str(bad) in done.stderr and not (tmp_path / "o.mcap").exists()

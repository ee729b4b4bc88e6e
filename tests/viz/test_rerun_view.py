"""mftool view: every kind of a tiny log drawn on its entity, read back from the .rrd with RrdReader."""

from __future__ import annotations

import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader
from viz_logs import DT_NS, H, K, N, W, keypoints_msg, write_full_log

from mftool.cli.main import main
from mftool.errors import ConfigError, InputError, LogError
from mftool.log import convert
from mftool.log._generated.task_pb2 import Task
from mftool.log.channels import CHANNELS
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter
from mftool.viz import ViewConfig, view_log
from mftool.viz.rerun_view import drawer_for, recording_id_for


def read_rrd(path: Path) -> tuple[dict[str, int], dict[str, set[str]], dict[str, set[str]]]:
    """Rows, component columns and timelines per entity path of an .rrd."""
    rows: dict[str, int] = defaultdict(int)
    columns: dict[str, set[str]] = defaultdict(set)
    timelines: dict[str, set[str]] = defaultdict(set)
    for chunk in RrdReader(path).stream().to_chunks():
        entity = chunk.entity_path
        rows[entity] += chunk.num_rows
        columns[entity] |= {n for n in chunk.to_record_batch().schema.names if ":" in n}
        timelines[entity] |= set(chunk.timeline_names)
    return dict(rows), dict(columns), dict(timelines)


# entity -> (topic whose message count is its row count (None: static), component columns it must have)
EXPECTED: dict[str, tuple[str | None, set[str]]] = {
    "/world": (None, {"ViewCoordinates:xyz"}),
    "/world/camera": ("/camera/extrinsics", {"Transform3D:translation", "TransformAxes3D:axis_length"}),
    "/world/camera/image": ("/camera/calibration", {"Pinhole:image_from_camera", "Pinhole:camera_xyz"}),
    "/world/camera/image/color": ("/camera/color", set()),
    "/world/camera/image/depth": ("/camera/depth", {"DepthImage:buffer", "DepthImage:meter"}),
    "/world/camera/image/masks": (None, {"AnnotationContext:context"}),
    "/world/camera/image/masks/tool": (None, {"SegmentationImage:buffer"}),
    "/world/camera/image/masks/target": (None, {"SegmentationImage:buffer"}),
    "/world/camera/image/hand": ("/hand/keypoints", {"Points2D:positions", "Points2D:labels"}),
    "/world/camera/hand/keypoints": ("/hand/keypoints", {"Points3D:positions", "Points3D:labels"}),
    "/world/camera/hand/keypoints/skeleton": ("/hand/keypoints", {"LineStrips3D:strips"}),
    "/world/target": ("/extract/target_frame", {"Transform3D:quaternion", "TransformAxes3D:axis_length"}),
    "/world/target/extract/keypoints": ("/extract/keypoints", {"Points3D:positions", "Points3D:labels"}),
    "/world/target/extract/keypoints/axis": ("/extract/keypoints", {"Arrows3D:vectors"}),
    "/world/target/extract/function_frames": ("/extract/function_frames", {"Arrows3D:vectors"}),
    "/world/target/extract/tool_pose": ("/extract/tool_pose", {"Transform3D:translation"}),
    "/world/camera/gt/keypoints": ("/gt/keypoints", {"Points3D:positions"}),
    "/world/camera/gt/keypoints/axis": ("/gt/keypoints", {"Arrows3D:origins"}),
    "/world/gt/tool_pose": ("/gt/tool_pose", {"Transform3D:translation"}),
    "/world/target/transfer/keypoints": ("/transfer/keypoints", {"Points3D:labels"}),
    "/world/target/transfer/keypoints/axis": ("/transfer/keypoints", {"Arrows3D:vectors"}),
    "/world/target/align/candidates/0": (None, {"Arrows3D:colors"}),
    "/world/target/align/candidates/1": (None, {"Arrows3D:colors"}),
    "/world/target/align/function_keyframe/pi_func": ("/align/function_keyframe", {"Arrows3D:vectors"}),
    "/world/target/align/function_keyframe/pi_init": ("/align/function_keyframe", {"Arrows3D:vectors"}),
    "/world/target/plan/tool_trajectory": ("/plan/tool_trajectory", {"LineStrips3D:strips"}),
    "/world/target/plan/tool_trajectory/keyframes": ("/plan/tool_trajectory", {"Arrows3D:origins"}),
    "/world/plan/ee_trajectory": ("/plan/ee_trajectory", {"LineStrips3D:strips"}),
    "/world/plan/ee_trajectory/keyframes": ("/plan/ee_trajectory", {"Arrows3D:vectors"}),
    "/world/plan/grasp": ("/plan/grasp", {"Transform3D:translation", "TransformAxes3D:axis_length"}),
    "/task": ("/task", {"TextDocument:text"}),
    "/world/camera/image/extract/tool_mask": ("/extract/tool_masks", {"SegmentationImage:buffer"}),
    "/world/target/extract/points": ("/extract/points", {"Points3D:positions", "Points3D:colors"}),
    "/plots/evidence/tool_speed_cm_s": ("/extract/evidence", {"Scalars:scalars"}),
    "/plots/evidence/tool_target_cm": ("/extract/evidence", {"Scalars:scalars"}),
    "/plots/evidence/tilt_deg": ("/extract/evidence", {"Scalars:scalars"}),
    "/plots/evidence/tool_height_cm": ("/extract/evidence", {"Scalars:scalars"}),
    "/plots/evidence/hand_tool_cm": (None, {"Scalars:scalars"}),
    "/plots/track/inlier_ratio": ("/extract/track", {"Scalars:scalars"}),
    "/plots/track/rmse_mm": ("/extract/track", {"Scalars:scalars"}),
    "/plots/track/fitness": ("/extract/track", {"Scalars:scalars"}),
    "/extract/track": (None, {"TextLog:text", "TextLog:level"}),
    "/extract/function_plan": (None, {"TextLog:text"}),
    "/sim/success": ("/sim/success", {"TextDocument:text", "TextDocument:media_type"}),
}


@pytest.fixture(scope="module")
def full_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, int]]:
    path = tmp_path_factory.mktemp("viz") / "full.mcap"
    return path, write_full_log(path)


@pytest.fixture(scope="module")
def full_rrd(full_log: tuple[Path, dict[str, int]]) -> tuple[Path, dict[str, int]]:
    log, counts = full_log
    out = log.with_name("full_lib.rrd")
    result = view_log(log, ViewConfig(out_path=out))
    assert result.rrd_path == out
    assert result.skipped == {"/extract/backend_answers": 1}
    assert result.drawn == {t: n for t, n in counts.items() if t != "/extract/backend_answers"}
    return out, counts


def test_every_kind_is_drawn_on_its_entity(full_rrd: tuple[Path, dict[str, int]]) -> None:
    out, counts = full_rrd
    rows, columns, timelines = read_rrd(out)
    drawn = {e for e in rows if not e.startswith("/__")}
    assert drawn == set(EXPECTED)
    for entity, (topic, components) in EXPECTED.items():
        assert components <= columns[entity], entity
        if topic is not None:
            assert rows[entity] == counts[topic], entity
            assert {"frame", "time"} <= timelines[entity], entity
    assert rows["/world/camera/image/masks/tool"] == rows["/world/camera/image/masks/target"] == N
    assert rows["/world/target/align/candidates/0"] == rows["/world/target/align/candidates/1"] == 1
    assert rows["/plots/evidence/hand_tool_cm"] == N - 1  # NaN (no hand) is left out
    assert rows["/extract/track"] == 1  # one bridged frame
    # raw first frame -> Image, compressed later frames -> EncodedImage
    assert {"Image:buffer", "EncodedImage:blob"} <= columns["/world/camera/image/color"]


def test_keyframes_are_marked_at_their_frames(full_rrd: tuple[Path, dict[str, int]]) -> None:
    out, _ = full_rrd
    cols = _columns(out, "/extract/function_plan")
    texts = [t[0].split(" (")[0] for t in cols["TextLog:text"]]
    assert sorted(zip(cols["frame"], texts, strict=True)) == [
        (0, "pour: t_0"),
        (0, "pour: t_end"),
        (1, "pour: t_g"),
        (2, "pour: t_f"),
    ]


def test_depth_carries_its_metric_scale(full_rrd: tuple[Path, dict[str, int]]) -> None:
    out, _ = full_rrd
    for chunk in RrdReader(out).stream().to_chunks():
        if chunk.entity_path == "/world/camera/image/depth":
            meters = chunk.to_record_batch().column("DepthImage:meter").to_pylist()
            assert [m for row in meters for m in row] == [1000.0] * chunk.num_rows


def test_frame_timeline_counts_log_times(full_rrd: tuple[Path, dict[str, int]]) -> None:
    out, _ = full_rrd
    frames, seconds = [], []
    for chunk in RrdReader(out).stream().to_chunks():
        if chunk.entity_path == "/sim/success":
            batch = chunk.to_record_batch()
            frames += batch.column("frame").to_pylist()
            seconds += [t.total_seconds() for t in batch.column("time").to_pylist()]
    # log times 0, 1, 2 (frames) and 3 (stage outputs) come before the report at 4 * DT
    assert frames == [N + 1]
    assert seconds == pytest.approx([(N + 1) * DT_NS / 1e9])


def _columns(path: Path, entity: str) -> dict[str, list]:
    """Every component column of ``entity``, rows concatenated over its chunks."""
    out: dict[str, list] = defaultdict(list)
    for chunk in RrdReader(path).stream().to_chunks():
        if chunk.entity_path == entity:
            batch = chunk.to_record_batch()
            for name in batch.schema.names:
                out[name] += batch.column(name).to_pylist()
    return dict(out)


def test_pinhole_is_opencv_and_masks_carry_role_classes(full_rrd: tuple[Path, dict[str, int]]) -> None:
    out, _ = full_rrd
    pinhole = _columns(out, "/world/camera/image")
    # rerun stores the 3x3 column-major; camera_xyz RDF is [Right, Down, Forward] = [3, 2, 5]
    assert np.allclose(np.array(pinhole["Pinhole:image_from_camera"][0][0]).reshape(3, 3).T, K)
    assert pinhole["Pinhole:camera_xyz"] == [[[3, 2, 5]]]
    for role, class_id in (("tool", 1), ("target", 2)):
        buffers = _columns(out, f"/world/camera/image/masks/{role}")["SegmentationImage:buffer"]
        assert {v for row in buffers for v in row[0]} == {0, class_id}


def test_candidates_are_coloured_by_verdict(full_rrd: tuple[Path, dict[str, int]]) -> None:
    out, _ = full_rrd
    rejected = _columns(out, "/world/target/align/candidates/0")["Arrows3D:colors"]
    valid = _columns(out, "/world/target/align/candidates/1")["Arrows3D:colors"]
    assert rejected == [[0xDC3232FF] * 3] and valid == [[0x28C850FF] * 3]


def test_target_frame_is_placed_through_the_camera_extrinsics(full_log: tuple[Path, dict[str, int]]) -> None:
    log, _ = full_log
    out = log.with_name("target.rrd")
    view_log(log, ViewConfig(out_path=out))
    with LogReader(log) as reader:
        (ext,) = reader.read("/camera/extrinsics")
        (tgt,) = reader.read("/extract/target_frame")
    T = convert.from_frame_transform(ext.proto) @ convert.from_frame_transform(tgt.proto)
    (translation,) = _columns(out, "/world/target")["Transform3D:translation"]
    assert np.allclose(translation[0], T[:3, 3], atol=1e-6)


def test_recording_id_follows_log_content(full_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    log, _ = full_log
    out = tmp_path / "a.rrd"
    result = view_log(log, ViewConfig(out_path=out))
    (entry,) = RrdReader(out).recordings()
    assert entry.recording_id == result.recording_id == recording_id_for(log)
    other = tmp_path / "other.mcap"
    with LogWriter(other) as w:
        w.write("/task", Task(text="cut"), 0)
    assert recording_id_for(other) != result.recording_id


def test_colour_only_log_gives_only_the_image(tmp_path: Path) -> None:
    log = tmp_path / "color.mcap"
    with LogWriter(log) as w:
        for i in range(2):
            rgb = np.full((H, W, 3), 40 * i, np.uint8)
            w.write("/camera/color", convert.compressed_image(rgb, "png", i * DT_NS), i * DT_NS)
    result = view_log(log, ViewConfig())
    assert result.rrd_path == tmp_path / "color.rrd"
    rows, columns, _ = read_rrd(result.rrd_path)
    assert {e: n for e, n in rows.items() if not e.startswith("/__")} == {"/world/camera/image/color": 2}
    assert "EncodedImage:media_type" in columns["/world/camera/image/color"]


def test_cli_writes_the_recording_and_reports_json(
    full_log: tuple[Path, dict[str, int]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log, counts = full_log
    out = tmp_path / "cli.rrd"
    assert main(["view", str(log), "-o", str(out), "--json"]) == 0
    report = capsys.readouterr().out
    assert '"skipped": {\n    "/extract/backend_answers": 1\n  }' in report
    rows, _, _ = read_rrd(out)
    assert rows["/world/camera/image/depth"] == counts["/camera/depth"]
    assert not list(tmp_path.glob(".*.tmp"))


def test_unknown_frame_names_channel_and_frame(tmp_path: Path) -> None:
    log = tmp_path / "odd.mcap"
    with LogWriter(log) as w:
        w.write("/extract/keypoints", keypoints_msg(0, "gripper"), 0)
    with pytest.raises(LogError, match=r"\[/extract/keypoints\]: unknown frame 'gripper'"):
        view_log(log, ViewConfig())
    assert not list(tmp_path.glob("*.rrd")) and not list(tmp_path.glob(".*.tmp"))


def test_empty_frame_id_falls_back_to_the_registry_frame(tmp_path: Path) -> None:
    log = tmp_path / "noframe.mcap"
    with LogWriter(log) as w:
        w.write("/extract/keypoints", keypoints_msg(0, ""), 0)  # registry: target
        w.write("/gt/keypoints", keypoints_msg(0, ""), 0)  # registry: "camera or base" -> world
    rows, _, _ = read_rrd(view_log(log, ViewConfig()).rrd_path)
    assert {"/world/target/extract/keypoints", "/world/gt/keypoints"} <= set(rows)


def test_bad_inputs_raise_mftool_errors(full_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    log, _ = full_log
    with pytest.raises(InputError, match="overwrite the input"):
        view_log(log, ViewConfig(out_path=log))
    with pytest.raises(InputError, match="output folder does not exist"):
        view_log(log, ViewConfig(out_path=tmp_path / "missing" / "x.rrd"))
    with pytest.raises(ConfigError, match="axis length: expected a positive length"):
        ViewConfig(axis_length_m=0.0)


def test_every_registry_channel_is_drawn_but_backend_answers_and_scene() -> None:
    not_drawn = {
        "/extract/backend_answers",
        "/transfer/backend_answers",
        "/align/backend_answers",
        "/gt/scene",
    }
    for channel in CHANNELS:
        drawn = {drawer_for(channel.topic, name) is not None for name in channel.schema_names}
        assert drawn == {channel.topic not in not_drawn}, channel.topic


def _cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mftool.cli.main", "view", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


@pytest.mark.slow
def test_cli_bad_log_is_one_line_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    proc = _cli(str(bad))
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"mftool: error: {bad}: not an MCAP log (bad magic bytes at the start)"
    ]
    assert not list(tmp_path.glob("*.rrd"))


@pytest.mark.slow
def test_cli_spawn_without_display_is_one_line_error(
    full_log: tuple[Path, dict[str, int]], tmp_path: Path
) -> None:
    log, _ = full_log
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = _cli(str(log), "-o", str(tmp_path / "s.rrd"), "--spawn", env=env)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("mftool: error: --spawn: no display")


def test_progress_wraps_every_message_drawn(full_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    log, counts = full_log
    calls: list[tuple[str, int | None]] = []

    def progress(items, *, desc: str, total: int | None = None):
        calls.append((desc, total))
        return items

    view_log(log, ViewConfig(out_path=tmp_path / "p.rrd"), progress=progress)
    assert calls == [(f"drawing {log.name}", sum(counts.values()))]


def test_help_speaks_of_the_log_not_of_the_code(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["view", "--help"])
    text = capsys.readouterr().out
    assert "docs/viewing.md" in text and "(default: 0.05)" in text
    assert "ViewConfig" not in text and "mftool.viz" not in text

"""mftool extract end to end on small simulated demos, its error paths, and on the shared real recording."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mftool.errors import InputError, LogError
from mftool.eval.extract import score_extract
from mftool.geometry import se3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter
from mftool.sim.demo import DemoConfig, write_demo
from mftool.stages.extract import ExtractConfig, LogVideo, extract, first_masks, run_extract

ROOT = Path(__file__).resolve().parents[2]
REAL = ROOT.parent / "shared" / "data" / "hrt1_whiteboard_eraser"
SAMPLES = ROOT / "sample_logs"
EXTRACT_TOPICS = {
    "/extract/target_frame",
    "/extract/tool_pose",
    "/extract/track",
    "/extract/tool_masks",
    "/extract/evidence",
    "/extract/function_plan",
    "/extract/keypoints",
    "/extract/function_frames",
    "/extract/points",
}


@pytest.fixture(scope="module")
def cut_demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("extract") / "cut.mcap"
    write_demo(
        path,
        DemoConfig(
            function="cut", tool="knife", target="cutting_board", fps=7.5, width=320, height=180, particles=0
        ),
    )
    return path


@pytest.fixture(scope="module")
def cut_extract(cut_demo: Path) -> Path:
    out = cut_demo.with_name("cut.extract.mcap")
    run_extract(cut_demo, out)
    return out


def _copy(src: Path, dst: Path, drop: set[str]) -> Path:
    """``src`` without the topics in ``drop`` (a demo missing depth, masks or intrinsics)."""
    with LogReader(src) as r, LogWriter(dst) as w:
        for raw in r.iter_raw():
            if raw.channel.topic not in drop:
                w.copy(raw)
    return dst


def test_extract_writes_every_channel_for_every_frame(cut_demo: Path, cut_extract: Path) -> None:
    with LogReader(cut_demo) as demo, LogReader(cut_extract) as ext:
        n = demo.message_counts()["/camera/depth"]
        counts = ext.message_counts()
        assert EXTRACT_TOPICS <= set(counts)
        assert not any(t.startswith("/gt/") for t in counts)
        for topic in (
            "/extract/tool_pose",
            "/extract/keypoints",
            "/extract/function_frames",
            "/extract/track",
        ):
            assert counts[topic] == n, topic
        assert counts["/camera/color"] == counts["/camera/depth"] == n  # carried along for the next stage
        (plan,) = ext.read("/extract/function_plan")
        (step,) = plan.proto.steps
        assert step.function == "cut" and step.t_0 < step.t_g < step.t_f <= step.t_end < n
        # The keypoints are carried by the tool's motion: p_func^t = M_t M_{t_f}^-1 p_func^{t_f}.
        M = np.stack([convert.from_pose(m.proto.pose) for m in ext.read("/extract/tool_pose")])
        p = np.stack([convert.from_vec3(m.proto.p_func) for m in ext.read("/extract/keypoints")])
        carried = se3.apply(M @ se3.inverse(M[step.t_f]), p[step.t_f])
        assert np.allclose(carried, p, atol=1e-6)
        frame = ext.read("/extract/function_frames")[step.t_f].proto
        assert frame.normal_source
        assert np.allclose(convert.from_vec3(frame.origin), p[step.t_f], atol=1e-6)


def test_extract_is_close_to_the_truth_on_the_sample_pour(tmp_path: Path) -> None:
    # The bundled sample (320x180 at 5 fps, sensor noise): the mug is tracked through its pour. The issue's
    # targets per function are measured by bench/extract_quality.py; cut and scoop miss them today.
    demo = SAMPLES / "pour_demo.mcap"
    out = tmp_path / "pour.extract.mcap"
    run_extract(demo, out)
    s = score_extract(demo, out).summary()
    assert s["rot_err_median_deg"] < 5.0 and s["trans_err_median_m"] < 0.01, s
    assert s["t_f_err_15fps"] <= 6 and s["t_g_err_15fps"] <= 12, s
    assert s["target_z_err_deg"] < 5.0 and s["target_origin_err_m"] < 0.01, s
    assert s["keypoint_err_t0_m"]["p_func"] < 0.03 and s["keypoint_err_t0_m"]["p_center"] < 0.05, s


class MemoryVideo:
    """A video held in memory: the typed stage runs without any file."""

    def __init__(self, K: np.ndarray, frames: list) -> None:
        self.K, self._frames = K, frames

    def __len__(self) -> int:
        return len(self._frames)

    def frames(self):
        return iter(self._frames)

    def frame(self, index: int):
        return self._frames[index]

    def frames_at(self, indices):
        return (self._frames[i] for i in indices)

    def times_s(self) -> np.ndarray:
        return np.array([(f.t_ns - self._frames[0].t_ns) / 1e9 for f in self._frames])

    def has_hands(self) -> bool:
        return any(f.hands for f in self._frames)


def test_the_stage_is_a_function_of_typed_inputs(cut_demo: Path, cut_extract: Path) -> None:
    with LogReader(cut_demo) as reader:
        video = LogVideo(reader)
        memory = MemoryVideo(video.K, list(video.frames()))
        masks = first_masks(reader)
    result = extract(memory, ["cut"], masks)
    n = len(memory)
    assert result.M.shape == (n, 4, 4) and result.p_func.shape == result.p_grasp.shape == (n, 3)
    assert len(result.normal_source) == n and result.frames.n.shape == (n, 3)
    # The same numbers as the log the adapter wrote.
    with LogReader(cut_extract) as ext:
        p_func = np.stack([convert.from_vec3(m.proto.p_func) for m in ext.read("/extract/keypoints")])
        (plan,) = ext.read("/extract/function_plan")
    np.testing.assert_allclose(result.p_func, p_func, atol=1e-9)
    assert (result.plan[0].t_g, result.plan[0].t_f) == (plan.proto.steps[0].t_g, plan.proto.steps[0].t_f)
    # Function frames are orthonormal, with n normal to the function plane through p_func.
    R = result.frames.R
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), (n, 3, 3)), atol=1e-9)


def test_extract_is_deterministic(cut_demo: Path, cut_extract: Path, tmp_path: Path) -> None:
    again = tmp_path / "again.mcap"
    run_extract(cut_demo, again)
    assert again.read_bytes() == cut_extract.read_bytes()


def test_without_hand_keypoints_the_hand_is_estimated_and_recorded(cut_demo: Path, tmp_path: Path) -> None:
    bare = _copy(cut_demo, tmp_path / "nohands.mcap", {"/hand/keypoints"})
    out = tmp_path / "nohands.extract.mcap"
    summary = run_extract(bare, out)
    assert summary.hands.startswith("estimated by mediapipe")
    with LogReader(out) as ext:
        hands = ext.read("/hand/keypoints")
        answers = ext.read("/extract/backend_answers")
        assert {h.proto.source for h in hands} == {"mediapipe"}
        assert len(answers) == ext.message_counts()["/camera/depth"]  # one answer per frame, found or not
        assert len(hands) == sum(len(json.loads(a.proto.answer_json)) for a in answers)
        assert ext.read("/extract/function_plan")[0].proto.steps[0].t_g > 0
    # Without any hand estimate, the grasp point comes from the foreground that touches the tool.
    summary = run_extract(bare, out, ExtractConfig(hand_backend="none"))
    assert summary.hands.startswith("none")
    with LogReader(out) as ext:
        assert ext.read("/extract/keypoints")[0].proto.source_grasp == "contact"
        assert "/hand/keypoints" not in ext.topics()


@pytest.mark.parametrize(
    "drop, match",
    [
        ({"/camera/depth"}, r"\[/camera/depth\]: channel missing"),
        ({"/camera/calibration"}, r"\[/camera/calibration\]: channel missing"),
    ],
)
def test_a_log_missing_a_channel_is_one_clear_error_and_writes_nothing(
    cut_demo: Path, tmp_path: Path, drop: set[str], match: str
) -> None:
    bad = _copy(cut_demo, tmp_path / "bad.mcap", drop)
    out = tmp_path / "out.mcap"
    with pytest.raises(LogError, match=match):
        run_extract(bad, out)
    assert not out.exists() and not list(tmp_path.glob(".*.tmp"))


def test_the_function_comes_from_the_task_or_the_option(cut_demo: Path, tmp_path: Path) -> None:
    bare = _copy(cut_demo, tmp_path / "notask.mcap", {"/task"})
    with pytest.raises(InputError, match="no /task channel; pass --function"):
        run_extract(bare, tmp_path / "out.mcap")
    with pytest.raises(InputError, match="not a function"):
        run_extract(bare, tmp_path / "out.mcap", function="juggle")


def test_cli_error_is_one_line_without_traceback(cut_demo: Path, tmp_path: Path) -> None:
    bad = _copy(cut_demo, tmp_path / "nodepth.mcap", {"/camera/depth"})
    done = subprocess.run(
        [sys.executable, "-m", "mftool.cli.main", "extract", str(bad), "-o", str(tmp_path / "o.mcap")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert "/camera/depth" in done.stderr


@pytest.mark.slow
@pytest.mark.skipif(not REAL.is_dir(), reason="the shared real recording (../shared/data) is absent")
def test_extract_on_the_real_whiteboard_recording(tmp_path: Path) -> None:
    log = tmp_path / "wipe.mcap"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "mftool.cli.main",
            "import",
            "folder",
            str(REAL),
            "--fps",
            "20",
            "--mask",
            f"tool={REAL / 'masks' / 'tool_000000.png'}",
            "--mask",
            f"target={REAL / 'masks' / 'target_000000.png'}",
            "--task",
            "wipe the whiteboard with the eraser",
            "-o",
            str(log),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    out = tmp_path / "wipe.extract.mcap"
    summary = run_extract(log, out)
    assert summary.functions == ["brush"]
    (step,) = [s for s in summary.steps if s["function"] == "brush"][:1]
    # By eye (the recording's README): the hand closes on the eraser near frame 78, wipes from about 100 to 190.
    assert 60 <= step["t_g"] <= 100
    assert 95 <= step["t_f"] <= 200
    with LogReader(out) as ext:
        T = convert.from_frame_transform(ext.read("/extract/target_frame")[0].proto)
    # The board hangs on a wall facing the camera: its z points out of the wall, toward the camera.
    assert T[:3, 2] @ (-T[:3, 3] / np.linalg.norm(T[:3, 3])) > 0.7


def test_a_function_point_plugin_is_used_and_its_answer_recorded(cut_demo: Path, tmp_path: Path) -> None:
    from mftool import backends
    from mftool.perception.keypoints import Keypoint

    class FakeVLM:  # stands for a VLM asked for the function point on the t_f frame
        answer = None

        def __call__(self, *, function, tool_points, rgb, **_):
            assert rgb is not None and rgb.ndim == 3  # a learned finder gets the t_f image
            self.answer = {"pixel": [12, 34], "text": f"the {function} edge"}
            return Keypoint(tool_points[0], 0.9, "vlm")

    backends.register("function_point", "fake-vlm", FakeVLM)
    try:
        out = tmp_path / "vlm.extract.mcap"
        run_extract(cut_demo, out, ExtractConfig(function_point="fake-vlm"))
    finally:
        backends.unregister("function_point", "fake-vlm")
    with LogReader(out) as ext:
        assert ext.read("/extract/keypoints")[0].proto.source_func == "vlm"
        (answer,) = [
            a.proto for a in ext.read("/extract/backend_answers") if a.proto.step == "function_point"
        ]
        assert answer.backend == "fake-vlm" and json.loads(answer.answer_json)["text"] == "the cut edge"


def test_without_masks_the_tool_and_target_are_segmented_from_depth(tmp_path: Path) -> None:
    bare = _copy(SAMPLES / "pour_demo.mcap", tmp_path / "nomasks.mcap", {"/masks"})
    out = tmp_path / "nomasks.extract.mcap"
    summary = run_extract(bare, out)
    assert summary.masks == "from depth" and summary.steps[0]["function"] == "pour"
    s = score_extract(SAMPLES / "pour_demo.mcap", out).summary()
    assert s["target_origin_err_m"] < 0.02 and s["target_z_err_deg"] < 5.0, s  # the bowl, not the mug
    assert s["keypoint_err_t0_m"]["p_center"] < 0.03, s  # the mug, not the bowl

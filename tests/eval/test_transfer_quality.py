"""mftool.eval.transfer's table-1 figures: AKD, AP@15/30/45 and the rescaling to the paper's image width."""

from __future__ import annotations

from pathlib import Path

import pytest

from mftool.eval.transfer import TransferScore, nearest_part, summary
from mftool.log import convert
from mftool.log.reader import LogReader


def _score(px: float, width: int = 640, on_handle: bool = True) -> TransferScore:
    part = "handle" if on_handle else "body"
    return TransferScore("s.mcap", "pour", "mug", 0.02, 0.04, 0.01, px, width, 0.5, 0.5, part, on_handle)


def test_akd_is_the_mean_and_ap_the_share_within_each_threshold() -> None:
    s = summary([_score(10.0), _score(20.0), _score(40.0, on_handle=False), _score(50.0)])
    assert s["akd_px"] == pytest.approx(30.0) and s["on_handle"] == pytest.approx(75.0)
    assert (s["ap15"], s["ap30"], s["ap45"]) == (25.0, 50.0, 75.0)
    assert s["func_cm"] == pytest.approx(2.0) and s["grasp_cm"] == pytest.approx(4.0)


def test_pixels_scale_to_the_papers_image_width() -> None:
    s = summary([_score(10.0), _score(20.0, width=1280)], at_width_px=1280)
    assert s["akd_px"] == pytest.approx(20.0)  # 10 px at 640 wide is 20 px at 1280
    assert s["ap15"] == 0.0 and s["ap30"] == 100.0
    assert summary([]) == {}


def test_the_part_nearest_a_point_is_read_from_the_scenes_tool_spec() -> None:
    scene = Path(__file__).resolve().parents[2] / "sample_logs" / "cut_scene.mcap"
    with LogReader(scene) as reader:
        gt = reader.read("/gt/keypoints")[0].proto
        assert gt.frame_id == "base"
        grasp = nearest_part(reader, convert.from_vec3(gt.p_grasp))
        func = nearest_part(reader, convert.from_vec3(gt.p_func))
    assert grasp == ("handle", "handle")  # the cleaver's true grasp point lies on its handle
    assert func == ("blade", "handle")

"""mftool.eval.transfer's table-1 figures: AKD, AP@15/30/45 and the rescaling to the paper's image width."""

from __future__ import annotations

import pytest

from mftool.eval.transfer import TransferScore, summary


def _score(px: float, width: int = 640) -> TransferScore:
    return TransferScore("s.mcap", "pour", "mug", 0.02, 0.04, 0.01, px, width, 0.5, 0.5)


def test_akd_is_the_mean_and_ap_the_share_within_each_threshold() -> None:
    s = summary([_score(10.0), _score(20.0), _score(40.0), _score(50.0)])
    assert s["akd_px"] == pytest.approx(30.0)
    assert (s["ap15"], s["ap30"], s["ap45"]) == (25.0, 50.0, 75.0)
    assert s["func_cm"] == pytest.approx(2.0) and s["grasp_cm"] == pytest.approx(4.0)


def test_pixels_scale_to_the_papers_image_width() -> None:
    s = summary([_score(10.0), _score(20.0, width=1280)], at_width_px=1280)
    assert s["akd_px"] == pytest.approx(20.0)  # 10 px at 640 wide is 20 px at 1280
    assert s["ap15"] == 0.0 and s["ap30"] == 100.0
    assert summary([]) == {}

"""The /extract/points layout: clouds by role in one float32 PointCloud (x, y, z, role), and back."""

from __future__ import annotations

import numpy as np
import pytest

from mftool.errors import LogError
from mftool.log import convert


def test_role_cloud_round_trip_keeps_each_role_apart() -> None:
    rng = np.random.default_rng(0)
    tool, target = rng.normal(size=(5, 3)), rng.normal(size=(7, 3))
    msg = convert.role_cloud([tool, target], "target", 1_000)
    assert msg.frame_id == "target" and msg.point_stride == 16 and len(msg.data) == 12 * 16
    back = convert.from_role_cloud(msg)
    assert len(back) == 2
    np.testing.assert_allclose(back[0], tool, atol=1e-6)  # float32 on the wire
    np.testing.assert_allclose(back[1], target, atol=1e-6)


def test_a_cloud_of_another_layout_is_a_log_error() -> None:
    msg = convert.role_cloud([np.zeros((2, 3))], "target", 0)
    del msg.fields[3]
    with pytest.raises(LogError, match=r"fields \['x', 'y', 'z'\] and stride 16; expected x y z role"):
        convert.from_role_cloud(msg)

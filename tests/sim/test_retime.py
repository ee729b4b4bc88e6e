"""The expert's time scaling: a too-fast path keeps its shape and keyframes and ends within the Panda's
limits; the finite-difference rates it is measured by."""

import numpy as np
import pytest

from mftool import robot
from mftool.geometry import se3, so3
from mftool.sim.motions import min_jerk
from mftool.sim.retime import MARGIN, retime


def _path(duration_s: float, fps: float = 50.0, turn_rad: float = np.pi / 2, reach_m: float = 0.4):
    """A hold, then a min-jerk move 0.4 m along x while turning about z, then a hold."""
    t = np.arange(round(duration_s * fps) + 1) / fps
    s = min_jerk((t - 0.2) / (duration_s - 0.4))
    R = so3.exp(np.outer(s, [0.0, 0.0, turn_rad]))
    return t, se3.make(R, np.outer(s, [reach_m, 0.0, 0.0]))


def _within(t, T, margin=1.0):
    r = robot.ee_rates(t, T)
    return (
        r.speed_mps.max() <= margin * robot.MAX_SPEED_MPS
        and r.turn_rps.max() <= margin * robot.MAX_ANGULAR_SPEED_RPS
        and r.accel_mps2.max() <= margin * robot.MAX_ACCEL_MPS2
        and r.angular_accel_rps2.max() <= margin * robot.MAX_ANGULAR_ACCEL_RPS2
    )


def test_rates_of_a_steady_screw_motion_are_exact():
    t = np.linspace(0.0, 1.0, 11)
    T = se3.make(so3.exp(np.outer(t, [0.0, 0.0, 2.0])), np.outer(t, [0.3, 0.4, 0.0]))
    r = robot.ee_rates(t, T)
    np.testing.assert_allclose(r.speed_mps, 0.5)
    np.testing.assert_allclose(r.turn_rps, 2.0)
    np.testing.assert_allclose(r.accel_mps2, 0.0, atol=1e-9)
    np.testing.assert_allclose(r.angular_accel_rps2, 0.0, atol=1e-9)
    np.testing.assert_allclose(r.t_mid_s, t[:-1] + 0.05)


def test_a_fast_path_is_slowed_to_the_limits_with_its_shape_and_keyframes():
    t, T = _path(0.7)
    assert not _within(t, T)  # 90 degrees in 0.3 s: about 9 rad/s
    keep = [0, 10, len(t) - 1]
    t_new, T_new, frames = retime(t, T, keep, fps=50.0)
    assert _within(t_new, T_new, MARGIN + 1e-9)
    np.testing.assert_allclose(np.diff(t_new), 0.02)
    assert t_new[-1] > 2 * t[-1]
    assert frames[0] == 0 and frames[-1] == len(t_new) - 1
    for i, j in zip(keep, frames, strict=True):
        np.testing.assert_array_equal(T_new[j], T[i])
    # The same path: still on the x axis, turning about z in step with the distance travelled.
    np.testing.assert_allclose(T_new[:, 1:3, 3], 0.0, atol=1e-12)
    yaw = np.arctan2(T_new[:, 1, 0], T_new[:, 0, 0])
    np.testing.assert_allclose(yaw, T_new[:, 0, 3] / 0.4 * np.pi / 2, atol=2e-3)


def test_a_path_within_the_limits_is_left_as_it_is():
    t, T = _path(6.0, turn_rad=0.5, reach_m=0.2)
    t_new, T_new, frames = retime(t, T, [0, 100, len(t) - 1], fps=50.0)
    np.testing.assert_allclose(t_new, t)
    np.testing.assert_allclose(T_new, T, atol=1e-12)
    assert frames == [0, 100, len(t) - 1]


def test_retiming_is_deterministic():
    t, T = _path(0.5)
    a, b = retime(t, T, [0], fps=50.0), retime(t, T, [0], fps=50.0)
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()


@pytest.mark.parametrize("fps", [30.0, 50.0])
def test_kept_samples_land_on_frames_at_any_rate(fps):
    t, T = _path(0.9)
    t_new, T_new, frames = retime(t, T, [5, 30], fps=fps)
    np.testing.assert_allclose(np.diff(t_new), 1 / fps)
    np.testing.assert_array_equal(T_new[frames[0]], T[5])
    np.testing.assert_array_equal(T_new[frames[1]], T[30])

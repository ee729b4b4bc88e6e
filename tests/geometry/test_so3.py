import numpy as np
import pytest

from mftool.geometry import so3


def test_exp_log_round_trip_batched():
    rng = np.random.default_rng(0)
    w = rng.normal(size=(5, 7, 3))
    w *= (rng.uniform(0, np.pi - 1e-3, size=(5, 7, 1))) / np.linalg.norm(w, axis=-1, keepdims=True)
    R = so3.exp(w)
    assert R.shape == (5, 7, 3, 3)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(so3.log(R), w, atol=1e-9)


def test_log_near_pi():
    # Near angle pi the axis comes from the symmetric part of R; a naive formula divides by sin(pi) ~ 0.
    w = np.array([0.0, 0.0, np.pi - 1e-9])
    np.testing.assert_allclose(np.abs(so3.log(so3.exp(w))), np.abs(w), atol=1e-6)


def test_log_tiny_angle():
    w = np.array([1e-10, -2e-10, 3e-10])
    np.testing.assert_allclose(so3.log(so3.exp(w)), w, atol=1e-16)


def test_quaternion_order_is_xyzw_and_canonical():
    R = so3.exp(np.array([0.0, 0.0, np.pi / 2]))
    q = so3.to_quat(R)
    np.testing.assert_allclose(q, [0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)], atol=1e-12)
    np.testing.assert_allclose(so3.from_quat(-q), R, atol=1e-12)
    assert so3.to_quat(so3.from_quat(-q))[3] >= 0


def test_from_two_vectors_including_antiparallel():
    rng = np.random.default_rng(1)
    for a, b in [
        (rng.normal(size=3), rng.normal(size=3)),
        ([1.0, 0, 0], [-1.0, 0, 0]),
        ([0, 0, 2.0], [0, 0, 1.0]),
    ]:
        R = so3.from_two_vectors(np.array(a), np.array(b))
        np.testing.assert_allclose(
            R @ (np.array(a) / np.linalg.norm(a)), np.array(b) / np.linalg.norm(b), atol=1e-9
        )
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


def test_shape_guard_names_expected_shape():
    with pytest.raises(ValueError, match=r"expected shape \(\.\.\., 3, 3\)"):
        so3.log(np.eye(4))

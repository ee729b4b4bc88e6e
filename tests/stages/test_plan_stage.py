"""The plan stage around its optimiser: which steps the target is no obstacle in, and the reference the
trajectory follows, carried onto align's function keyframe."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from plan_logs import align_log

from mftool.geometry import se3, so3
from mftool.log.reader import LogReader
from mftool.stages.plan import read_inputs
from mftool.stages.plan.collision import Box
from mftool.stages.plan.stage import interaction_steps, plan


def _path(z: list[float]) -> np.ndarray:
    return se3.make(np.eye(3)[None].repeat(len(z), axis=0), np.array([[0.0, 0.0, h] for h in z]))


def test_every_return_to_the_target_after_the_keyframe_is_interaction():
    box = Box("target", np.eye(4), np.array([0.05, 0.05, 0.05]))
    # Down onto the box at step 2, up, a second strike at step 6, then away for good.
    T = _path([0.3, 0.1, 0.06, 0.06, 0.2, 0.2, 0.055, 0.2, 0.3, 0.3])
    assert interaction_steps(box, T, np.zeros((1, 3)), 2, 0.02) == ((2, 6),)
    assert interaction_steps(box, T, np.zeros((1, 3)), 0, 0.02) == ()


@pytest.fixture(scope="module")
def pour_inputs(tmp_path_factory: pytest.TempPathFactory):
    src = align_log(Path(tmp_path_factory.mktemp("plan_stage")) / "pour.align.mcap", "pour")
    with LogReader(src) as r:
        return read_inputs(r)


def test_the_plan_follows_the_demo_turned_with_the_keyframe(pour_inputs):
    """Align turns the demo's keyframe by the target's symmetry (here a quarter turn about the bowl's axis);
    the frames after it must turn along, not be pulled back toward the unturned demo's orientation."""
    turn = se3.make(so3.exp(np.array([0.0, 0.0, np.pi / 2])), np.zeros(3))
    inputs = dataclasses.replace(pour_inputs, T_func=turn @ pour_inputs.T_func)
    result = plan(inputs)
    t_g, t_f = inputs.t_g, inputs.t_f
    demo = inputs.T_demo[t_g:]
    carried = inputs.T_func @ se3.inverse(demo[t_f - t_g]) @ demo
    after = slice(t_f - t_g, len(demo))
    off = so3.log(np.swapaxes(carried[after, :3, :3], -1, -2) @ result.T_target_from_func[after, :3, :3])
    assert np.degrees(np.linalg.norm(off, axis=-1)).max() < 10.0

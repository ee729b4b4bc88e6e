"""The Franka Hand model: the tool's material point by point, what lies between the pads, finger depth."""

import numpy as np
import pytest

from mftool.geometry import se3, so3
from mftool.sim import assets, grip, oracle


def test_material_follows_the_physics_geoms_of_each_part():
    knife = assets.build("knife", 0)
    names = [p.name for p in knife.parts]
    handle = knife.part("handle")
    inside = handle.T_obj_from_part[:3, 3]
    outside = inside + np.array([0.0, 0.0, 0.2])
    m = grip.material(knife, np.array([inside, outside]))
    assert m.shape == (2, len(names))
    assert m[0, names.index("handle")] and not m[1].any()


def test_the_pads_of_the_experts_grasp_close_on_the_handle_at_its_width():
    for name in ("knife", "mug", "hammer", "sponge"):
        tool = assets.build(name, 0)
        T_tool_from_ee, width = oracle.grasp_hold(tool)
        section = grip.held_section(tool, T_tool_from_ee)
        assert section.share([p.name for p in tool.parts].index(tool.handle_part)) == 1.0
        assert section.opening_m == pytest.approx(width, abs=2 * grip.GRID_Y_M)
        assert not section.reaches_edge
        assert grip.finger_depth(tool, T_tool_from_ee, width)[0] <= grip.GRID_M / 2


def test_a_section_beyond_the_search_is_marked_and_air_is_empty():
    knife = assets.build("knife", 0)
    T_tool_from_ee, _ = oracle.grasp_hold(knife)
    along = T_tool_from_ee @ se3.make(so3.exp(np.array([0.0, 0.0, np.pi / 2])), np.zeros(3))
    section = grip.held_section(knife, along)  # fingers across the knife's length
    assert section.reaches_edge and section.opening_m >= 2 * grip.REACH_Y_M - 1e-9
    above = se3.make(np.eye(3), np.array([0.0, 0.0, 0.3])) @ T_tool_from_ee
    assert len(grip.held_section(knife, above).parts) == 0


def test_closed_fingers_are_inside_the_handle_by_half_its_width():
    knife = assets.build("knife", 0)
    T_tool_from_ee, width = oracle.grasp_hold(knife)
    depth, side = grip.finger_depth(knife, T_tool_from_ee, 0.0)
    assert depth == pytest.approx(width / 2, abs=grip.GRID_M)
    assert side in (1, -1)


def test_fingers_off_the_handles_middle_stop_at_its_width_and_centre_it():
    # The Franka Hand's fingers move together: the first to touch pushes the handle to the middle, so they
    # stop as far apart as the handle is wide, and the hand must open twice the farther side to pass it.
    hammer = assets.build("hammer", 0)
    T_tool_from_ee, width = oracle.grasp_hold(hammer)
    off = T_tool_from_ee @ se3.make(np.eye(3), np.array([0.0, 0.004, 0.0]))
    section = grip.held_section(hammer, off)
    assert section.width_m == pytest.approx(width, abs=2 * grip.GRID_Y_M)
    assert section.centre_m == pytest.approx(-0.004, abs=grip.GRID_Y_M)
    assert section.opening_m == pytest.approx(width + 0.008, abs=2 * grip.GRID_Y_M)

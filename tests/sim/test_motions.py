"""Scripted function motions: smooth, phased, keyframed, pivoting about p_func, seeded human variation."""

import numpy as np
import pytest
from sim_scenes import PAIRS

from mftool.errors import ConfigError
from mftool.geometry import se3, so3
from mftool.sim import assets
from mftool.sim.cavity import cavity
from mftool.sim.judges.trace import MAX_TILT_DEG
from mftool.sim.motions import (
    FUNCTIONS,
    HUMAN_HOLD,
    HUMAN_POUR_DEG,
    HUMAN_RETURN_FACTOR,
    HUMAN_SPEED_MPS,
    HUMAN_TURN_DPS,
    PHASES,
    function_motion,
    holding_rotation,
    human_pace,
    min_jerk,
    tilt,
)
from mftool.sim.physics import BRUSH_CRUMBS_RADIUS_M


def _motion(function: str, *, human: bool, seed: int = 0, fps: float = 30.0):
    tool, target = (assets.build(n, 0) for n in PAIRS[function])
    T_tool0 = se3.make(so3.exp(np.array([0.0, 0.0, 0.4])), np.array([0.45, -0.15, 0.0])) @ tool.T_rest
    T_target = se3.make(np.eye(3), np.array([0.55, 0.1, 0.0])) @ target.T_rest
    m = function_motion(
        function, tool, target, T_tool0, T_target, rng=np.random.default_rng(seed), fps=fps, human=human
    )
    return m, tool, target, T_tool0, T_target


def test_min_jerk_starts_and_ends_at_rest():
    tau = np.linspace(0, 1, 101)
    s = min_jerk(tau)
    assert s[0] == 0 and s[-1] == 1 and np.all(np.diff(s) >= 0)
    assert np.gradient(s, tau)[0] == pytest.approx(0, abs=1e-3)


def test_tilt_lowers_the_functional_end():
    R = tilt(holding_rotation(np.array([1.0, 0.0, 0.0])), np.deg2rad(90))
    np.testing.assert_allclose(R[:, 0], [0, 0, -1], atol=1e-12)


@pytest.mark.parametrize("function", FUNCTIONS)
@pytest.mark.parametrize("human", [True, False])
def test_motion_is_smooth_phased_and_keyframed(function, human):
    m, tool, _, T_tool0, _ = _motion(function, human=human)
    k = m.keyframes
    assert 0 == k["t_0"] < k["t_g"] < k["t_f"] < k["t_end"] == len(m.t_s) - 1
    assert set(m.phase) <= set(PHASES) and len(m.phase) == len(m.t_s)
    np.testing.assert_allclose(m.T_world_from_tool[0], T_tool0, atol=1e-12)
    assert m.phase[k["t_f"]] == "function"
    # The tool rests until the grasp (human demos: while the hand reaches).
    np.testing.assert_allclose(
        m.T_world_from_tool[: k["t_g"] + 1], np.broadcast_to(T_tool0, (k["t_g"] + 1, 4, 4)), atol=1e-12
    )
    if human:
        assert {"rest", "approach", "grasp"} <= set(m.phase[: k["t_g"] + 1])
        np.testing.assert_allclose(m.T_world_from_tool[-1], T_tool0, atol=1e-9)  # put back
    p = se3.apply(m.T_world_from_tool, tool.keypoints["function"])
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) * 30.0
    assert speed.max() < 3.0  # m/s: no jumps between frames
    assert np.all(m.T_world_from_tool[:, 2, 3] > -0.01)


def test_pour_tilts_about_the_lip_over_the_bowl():
    m, tool, target, _, T_target = _motion("pour", human=False)
    t_f = m.keyframes["t_f"]
    T = m.T_world_from_tool[t_f]
    assert np.degrees(np.arccos(T[2, 2])) > 90  # the mouth faces down
    lip = se3.apply(T, tool.keypoints["function"])
    centre = se3.apply(T_target, target.keypoints["interaction"])
    assert np.hypot(*(lip - centre)[:2]) < 0.01 and 0.02 < lip[2] - centre[2] < 0.1


def test_bottle_tilts_until_its_shoulder_slopes_down_to_the_mouth():
    tool, target = assets.build("bottle", 0), assets.build("bowl", 0)
    T_target = se3.make(np.eye(3), np.array([0.55, 0.1, 0.0])) @ target.T_rest
    m = function_motion(
        "pour", tool, target, tool.T_rest, T_target, rng=np.random.default_rng(0), fps=30.0, human=False
    )
    T = m.T_world_from_tool[m.keyframes["t_f"]]
    T_cav, r_in, _, z1 = cavity(tool)
    corner = se3.apply(T @ T_cav, [r_in, 0.0, z1])  # where the body's wall meets the shoulder, lip side
    neck = tool.part(tool.interaction_part)  # a ring: the shoulder ends at its inner bottom edge
    r_neck, wall, half = neck.size
    mouth = se3.apply(T @ neck.T_obj_from_part, [r_neck - wall, 0.0, -half])
    assert mouth[2] < corner[2] - 0.004  # beads in that corner roll out over the shoulder, none stay dammed


def test_pound_strikes_the_nail_head_fast():
    m, tool, target, _, T_target = _motion("pound", human=False, fps=100.0)
    p = se3.apply(m.T_world_from_tool, tool.keypoints["function"])
    head = se3.apply(T_target, target.keypoints["interaction"])
    striking = np.array([ph == "function" for ph in m.phase])
    below = np.flatnonzero(striking & (p[:, 2] < head[2]))
    assert len(below) and np.hypot(*(p[below] - head)[:, :2].T).max() < 0.005
    assert (-np.diff(p[:, 2]) * 100.0).max() > 0.8  # m/s downward before impact


def test_robot_motion_is_repeatable_and_human_motion_varies_by_seed():
    a, b = _motion("cut", human=False, seed=1)[0], _motion("cut", human=False, seed=2)[0]
    np.testing.assert_array_equal(a.T_world_from_tool, b.T_world_from_tool)
    h1, h1b, h2 = (_motion("cut", human=True, seed=s)[0] for s in (1, 1, 2))
    np.testing.assert_array_equal(h1.T_world_from_tool, h1b.T_world_from_tool)
    assert len(h1.t_s) != len(h2.t_s) or not np.allclose(h1.T_world_from_tool, h2.T_world_from_tool)


def test_unknown_function_is_refused():
    tool, target = assets.build("mug", 0), assets.build("bowl", 0)
    with pytest.raises(ConfigError, match="unknown function"):
        function_motion(
            "stir", tool, target, np.eye(4), np.eye(4), rng=np.random.default_rng(0), fps=30, human=False
        )


SCOOP_TOOLS = [e.name for e in assets.catalog() if e.role == "tool" and e.function == "scoop"]


@pytest.mark.parametrize("name", SCOOP_TOOLS)
def test_scoop_reaches_the_dish_floor_clear_of_the_rim_then_drags_and_levels(name):
    tool, target = assets.build(name, 0), assets.build("tub", 0)
    T_target = se3.make(np.eye(3), np.array([0.55, 0.1, 0.0])) @ target.T_rest
    T_tool0 = se3.make(np.eye(3), np.array([0.45, -0.15, 0.0])) @ tool.T_rest
    m = function_motion(
        "scoop", tool, target, T_tool0, T_target, rng=np.random.default_rng(0), fps=30.0, human=False
    )
    T_cav, r_in, z0, z1 = cavity(target)
    T = m.T_world_from_tool[m.keyframes["t_f"]]
    q = se3.apply(se3.inverse(T_target @ T_cav) @ T, assets.render_mesh(tool).vertices)
    assert z0 < q[:, 2].min() < z0 + 0.008  # the bowl's lowest point just above the floor
    outside = np.hypot(q[:, 0], q[:, 1]) > r_in
    assert not outside.any() or q[outside, 2].min() > z1  # nothing outside the wall is below the rim
    assert q[:, 2].max() > z1  # the handle stands out of the dish
    # Then it moves through the heap (a spoon drags along the floor, a cup is pushed 3 cm) and comes out
    # levelled.
    p_f = se3.apply(T, tool.keypoints["function"])
    p_end = se3.apply(m.T_world_from_tool[-1], tool.keypoints["function"])
    assert np.hypot(*(p_end - p_f)[:2]) > 0.029
    assert np.degrees(np.arccos(m.T_world_from_tool[-1, 2, 2])) < 10.0


TOOLS = [e for e in assets.catalog() if e.role == "tool"]


@pytest.mark.parametrize("entry", TOOLS, ids=[e.name for e in TOOLS])
def test_every_tool_is_turned_between_rest_and_use(entry):
    """A plan never tilted from the rest pose is a real fault for every tool (the "untilted" control):
    the tool's up axis turns by more than the checks' tilt limit during the motion."""
    tool, target = assets.build(entry.name, 0), assets.build(entry.default_target, 0)
    T_target = se3.make(np.eye(3), np.array([0.55, 0.1, 0.0])) @ target.T_rest
    T_tool0 = se3.make(np.eye(3), np.array([0.45, -0.15, 0.0])) @ tool.T_rest
    m = function_motion(
        entry.function, tool, target, T_tool0, T_target, rng=np.random.default_rng(0), fps=30.0, human=False
    )
    up0 = m.T_world_from_tool[0, :3, 2]
    turned = np.degrees(np.arccos(np.clip(m.T_world_from_tool[:, :3, 2] @ up0, -1, 1))).max()
    assert turned > MAX_TILT_DEG


def test_human_pace_spans_careful_to_brisk():
    careful, brisk = human_pace(0.0), human_pace(1.0)
    assert (careful.speed_mps, careful.turn_dps, careful.hold) == (
        HUMAN_SPEED_MPS[0],
        HUMAN_TURN_DPS[0],
        HUMAN_HOLD[0],
    )
    assert (brisk.speed_mps, brisk.turn_dps) == (HUMAN_SPEED_MPS[1], HUMAN_TURN_DPS[1])
    mid = human_pace(0.5)
    assert careful.speed_mps < mid.speed_mps < brisk.speed_mps and careful.hold > mid.hold > brisk.hold


def _human(function: str, briskness: float, fps: float = 60.0):
    tool, target = (assets.build(n, 0) for n in PAIRS[function])
    T_tool0 = se3.make(np.eye(3), np.array([0.40, 0.0, 0.0])) @ tool.T_rest
    T_target = se3.make(np.eye(3), np.array([0.58, 0.05, 0.0])) @ target.T_rest
    pace = human_pace(briskness)
    m = function_motion(
        function,
        tool,
        target,
        T_tool0,
        T_target,
        rng=np.random.default_rng(3),
        fps=fps,
        human=True,
        pace=pace,
    )
    return m, tool, pace


@pytest.mark.parametrize("function", FUNCTIONS)
def test_human_moves_keep_to_their_pace(function):
    for briskness in (0.0, 1.0):
        m, _, pace = _human(function, briskness)
        T = m.T_world_from_tool
        centre = T[:, :3, 3]
        speed = np.linalg.norm(np.diff(centre, axis=0), axis=1) * 60.0
        turn = np.linalg.norm(so3.log(np.einsum("nji,njk->nik", T[:-1, :3, :3], T[1:, :3, :3])), axis=-1)
        k = m.keyframes
        if function != "pound":  # a hammer's strike is not paced
            # Up to the function, as fast as the pace; after it (tilting back, carrying back) at most
            # HUMAN_RETURN_FACTOR faster.
            assert speed[: k["t_f"]].max() <= pace.speed_mps * 1.02
            assert speed.max() <= pace.speed_mps * HUMAN_RETURN_FACTOR * 1.02
            # At work (up to t_f: a pour's tilt) the tool turns at the pace's own rate.
            working = np.array([ph == "function" for ph in m.phase[1:]])
            working[k["t_f"] :] = False
            if working.any():
                assert np.degrees(turn[working].max()) * 60.0 <= pace.turn_dps * 1.02
        assert 4.0 < m.t_s[-1] < 20.0


@pytest.mark.parametrize("function", FUNCTIONS)
def test_a_careful_demo_takes_longer_than_a_brisk_one(function):
    careful, brisk = (_human(function, b, fps=15.0)[0] for b in (0.0, 1.0))
    assert careful.t_s[-1] > 1.4 * brisk.t_s[-1]


def test_a_human_pour_tips_past_level_and_the_robot_keeps_its_angle():
    human = _human("pour", 0.0)[0]
    tilt_deg = np.degrees(np.arccos(np.clip(human.T_world_from_tool[:, 2, 2], -1, 1)))
    assert HUMAN_POUR_DEG[0] - 1 < tilt_deg.max() < HUMAN_POUR_DEG[1] * 1.1 + 1
    robot = _motion("pour", human=False)[0]
    assert np.degrees(np.arccos(robot.T_world_from_tool[robot.keyframes["t_f"], 2, 2])) > 100


@pytest.mark.parametrize(("name", "lanes"), [("long_brush", 2), ("scrub_brush", 1)])
def test_the_robot_brushes_side_by_side_where_the_face_is_narrower_than_the_crumbs(name, lanes):
    tool, target = assets.build(name, 0), assets.build("plate", 0)
    T_tool0 = se3.make(np.eye(3), np.array([0.45, -0.15, 0.0])) @ tool.T_rest
    T_target = se3.make(np.eye(3), np.array([0.55, 0.1, 0.0])) @ target.T_rest
    for human, want in ((False, lanes), (True, 1)):
        m = function_motion(
            "brush", tool, target, T_tool0, T_target, rng=np.random.default_rng(0), fps=50.0, human=human
        )
        p = se3.apply(m.T_world_from_tool, tool.keypoints["function"])
        side = m.T_world_from_tool[m.keyframes["t_f"], :3, 1]
        on = p[:, 2] < p[m.keyframes["t_f"], 2] + 1e-4  # the face pressed onto the plate
        offsets = np.unique(np.round((p[on] - p[m.keyframes["t_f"]]) @ side, 3))
        assert len(offsets) == want, offsets
        if want > 1:  # the strokes span the crumbs' width, less one face width
            width = np.ptp(offsets)
            assert 2 * BRUSH_CRUMBS_RADIUS_M - 0.03 < width < 2 * BRUSH_CRUMBS_RADIUS_M

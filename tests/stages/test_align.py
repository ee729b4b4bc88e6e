"""The align stage's pure core: the three primitives and their composition, the geometric evaluator, the
refinement loop's resampling, symmetry repositioning and determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from align_inputs import BOWL_R, bowl_points, box_points, mug_at_rest, pour_inputs, pour_motion

from mftool import backends
from mftool.geometry import se3, so3
from mftool.geometry.function_frame import NORMAL_SIDE, NORMAL_UXV, FunctionFrame, function_frame
from mftool.stages.align import (
    AlignConfig,
    GeometricEvaluator,
    Goal,
    KeyframeState,
    Verdict,
    align,
    compose,
    initial_frame,
    keyframe_state,
)
from mftool.stages.align.evaluate import PASS, RULES, TargetShape, check_plane, check_support
from mftool.stages.align.primitives import (
    Spread,
    axis_alignment,
    plane_alignment,
    point_alignment,
    resample,
    roll_deg,
)
from mftool.stages.align.stage import goal_point
from mftool.stages.align.symmetry import REVOLUTION, hand_side, repositioning, target_symmetry
from mftool.testing import assert_pose_close, random_pose


def _unit(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return x / np.linalg.norm(x)


def _random_frame(rng: np.random.Generator) -> FunctionFrame:
    p = rng.normal(size=(3, 3)) * 0.1
    return function_frame(p[0], p[1], p[2])


# --- the primitives ---------------------------------------------------------------------------------------


def test_point_primitive_carries_the_function_point_onto_its_goal() -> None:
    T = point_alignment(np.array([0.1, 0.2, 0.3]), np.array([-0.05, 0.0, 0.07]))
    np.testing.assert_allclose(se3.apply(T, [0.1, 0.2, 0.3]), [-0.05, 0.0, 0.07], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.eye(3))


def test_axis_primitive_turns_v_onto_the_goal_axis_about_the_function_point() -> None:
    v, axis, q = _unit([1.0, 0.2, 0.1]), _unit([-0.3, 0.1, -0.9]), np.array([0.2, 0.0, 0.05])
    T = axis_alignment(v, axis, q)
    np.testing.assert_allclose(se3.rotate(T, v), axis, atol=1e-12)
    np.testing.assert_allclose(se3.apply(T, q), q, atol=1e-12)
    # the smallest such rotation: its axis is perpendicular to both
    w = so3.log(T[:3, :3])
    assert abs(w @ v) < 1e-9 and abs(w @ axis) < 1e-9


def test_plane_primitive_turns_n_onto_the_goal_normal_about_the_axis() -> None:
    axis, q = _unit([0.0, 0.3, -1.0]), np.array([0.0, 0.1, 0.2])
    n = _unit(np.cross(axis, [1.0, 0.0, 0.0]))
    normal = so3.exp(np.radians(70.0) * axis) @ n
    T = plane_alignment(n, normal, axis, q)
    np.testing.assert_allclose(se3.rotate(T, n), normal, atol=1e-12)
    np.testing.assert_allclose(se3.rotate(T, axis), axis, atol=1e-12)
    np.testing.assert_allclose(se3.apply(T, q + 0.1 * axis), q + 0.1 * axis, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_composition_recovers_a_known_motion(seed: int) -> None:
    """A tool frame moved by a known pose: the goal its moved frame sets is met by that pose, exactly."""
    rng = np.random.default_rng(seed)
    pi0 = _random_frame(rng)
    T_true = random_pose(rng, max_translation_m=0.3)
    T, pi_func = compose(pi0, Goal.of(pi0.transformed(T_true)))
    assert_pose_close(T, T_true, atol_m=1e-9, atol_deg=1e-6)
    assert_pose_close(pi_func.T, pi0.transformed(T_true).T, atol_m=1e-9, atol_deg=1e-6)


def test_pi_func_keeps_the_test_tools_own_grasp_vector() -> None:
    rng = np.random.default_rng(7)
    pi0, demo = _random_frame(rng), _random_frame(rng)
    T, pi_func = compose(pi0, Goal.of(demo))
    np.testing.assert_allclose(pi_func.v, demo.v, atol=1e-9)
    np.testing.assert_allclose(pi_func.n, demo.n, atol=1e-9)
    np.testing.assert_allclose(pi_func.origin, demo.origin, atol=1e-12)
    np.testing.assert_allclose(pi_func.u, se3.rotate(T, pi0.u), atol=1e-12)


@pytest.mark.parametrize("primitive", ["point", "axis", "plane"])
def test_resampling_stays_within_its_spread_and_moves_only_its_primitive(primitive: str) -> None:
    rng = np.random.default_rng(3)
    goal = Goal.of(_random_frame(rng))
    spread = Spread(point_m=0.02, axis_deg=20.0, plane_step_deg=30.0)
    for index in range(50):
        g = resample(goal, goal, primitive, spread, rng, index)
        assert abs(g.axis @ g.normal) < 1e-9 and abs(np.linalg.norm(g.normal) - 1) < 1e-9
        if primitive == "point":
            assert 0 < np.linalg.norm(g.point - goal.point) <= 0.02
            np.testing.assert_array_equal(g.axis, goal.axis)
        elif primitive == "axis":
            assert np.degrees(np.arccos(np.clip(g.axis @ goal.axis, -1, 1))) <= 20.0 + 1e-9
            np.testing.assert_array_equal(g.point, goal.point)
        else:
            np.testing.assert_array_equal(g.axis, goal.axis)
            np.testing.assert_array_equal(g.point, goal.point)
            turn = np.degrees(np.arctan2(np.cross(goal.normal, g.normal) @ goal.axis, goal.normal @ g.normal))
            assert turn == pytest.approx(roll_deg(index, 30.0), abs=1e-6)


def test_the_plane_sweep_covers_the_full_turn_nearest_the_demos_roll_first() -> None:
    first_pass = [roll_deg(i, 15.0) for i in range(23)]
    assert sorted(first_pass) == [a for a in range(-165, 181, 15) if a != 0]
    assert [abs(a) for a in first_pass] == sorted(abs(a) for a in first_pass)
    assert [roll_deg(i, 15.0) for i in (23, 24)] == [7.5, -7.5]  # the next pass fills the gaps


def test_pi_init_takes_its_normal_of_the_demos_kind() -> None:
    """A nearly straight tool (u and v 1 degree from collinear, where extract would take its side axis) gets
    u x v when the demo's frame has u x v, and the side axis when the demo's has it, even where u x v is
    well defined: the plane primitive must align normals of one kind."""
    kp, tool = mug_at_rest()
    q_func, q_center = np.array([0.0, 0.0, 0.0]), np.array([0.1, 0.0, 0.0])
    q_grasp = np.array([0.2, 0.0, 0.2 * np.tan(np.radians(1.0))])
    straight = initial_frame(q_func, q_grasp, q_center, tool, NORMAL_UXV)
    assert straight.normal_source == NORMAL_UXV
    np.testing.assert_allclose(np.abs(straight.n), [0.0, 1.0, 0.0], atol=1e-9)
    mug = initial_frame(kp["q_func"], kp["q_grasp"], kp["q_center"], tool, NORMAL_SIDE)
    assert mug.normal_source == NORMAL_SIDE
    assert abs(mug.n @ np.cross(mug.u, mug.v) / np.linalg.norm(np.cross(mug.u, mug.v))) < 0.99
    demo = dataclasses.replace(pour_inputs().pi_demo, normal_source=NORMAL_SIDE)
    assert align(pour_inputs(pi_demo=demo)).pi_init.normal_source == NORMAL_SIDE


# --- the evaluator -------------------------------------------------------------------------------------------


def _pour_state(T: np.ndarray | None = None) -> KeyframeState:
    inputs = pour_inputs()
    T = pour_motion() if T is None else T
    return keyframe_state(inputs, function_frame(inputs.q_func, inputs.q_grasp, inputs.q_center), T)


def test_evaluator_accepts_a_pour_over_the_bowl() -> None:
    verdict = GeometricEvaluator()(_pour_state())
    assert verdict.valid, verdict.reason
    assert verdict.blamed == "" and verdict.score == 1.0


def _about_lip(R: np.ndarray) -> np.ndarray:
    q = se3.apply(pour_motion(), mug_at_rest()[0]["q_func"])
    return se3.make(R, q - R @ q) @ pour_motion()


@pytest.mark.parametrize(
    ("name", "T", "blamed", "words"),
    [
        (
            "lip beside the bowl",
            se3.make(np.eye(3), [0.12, 0.0, 0.0]) @ pour_motion(),
            "point",
            "outside its opening",
        ),
        ("lip down in the bowl", se3.make(np.eye(3), [0.0, 0.0, -0.05]) @ pour_motion(), "point", "top"),
        ("mug upright", se3.make(np.eye(3), [-0.2, 0.0, 0.06]), "axis", "points away"),
        ("mouth turned up", _about_lip(so3.exp(np.pi * _unit([0.3, 0.0, -0.9]))), "plane", "below"),
    ],
)
def test_evaluator_blames_the_primitive_at_fault(name: str, T: np.ndarray, blamed: str, words: str) -> None:
    verdict = GeometricEvaluator()(_pour_state(T))
    assert not verdict.valid, name
    assert verdict.blamed == blamed, (name, verdict)
    assert words in verdict.reason, (name, verdict.reason)
    assert 0.0 <= verdict.score < 1.0


def test_a_keyframe_that_sinks_the_tool_into_the_table_is_invalid() -> None:
    rule, good = RULES["pour"], _pour_state()
    shape = TargetShape.of(good.target_points)
    assert check_support(rule, shape, good) == PASS
    sunk = _pour_state(se3.make(np.eye(3), [0.0, 0.0, -0.3]) @ pour_motion())
    why, short = check_support(rule, shape, sunk)
    assert "below the support the target stands on" in why and short > 0


def test_of_two_invalid_keyframes_the_nearer_valid_scores_higher() -> None:
    near, far = (
        GeometricEvaluator()(_pour_state(se3.make(np.eye(3), [dx, 0.0, 0.0]) @ pour_motion()))
        for dx in (0.06, 0.12)
    )
    assert not near.valid and not far.valid and near.blamed == far.blamed == "point"
    assert 0.0 < far.score < near.score < 1.0


def test_evaluator_finds_the_tool_inside_the_target() -> None:
    """A target that reaches up into the mug's body (a second bowl stacked in the first)."""
    state = _pour_state()
    body = state.tool_points[np.linalg.norm(state.tool_points - state.frame.origin, axis=1) > 0.04][:5]
    state = dataclasses.replace(state, target_points=np.concatenate([state.target_points, body + 0.001]))
    verdict = GeometricEvaluator()(state)
    assert not verdict.valid and verdict.blamed == "point" and "collide" in verdict.reason


# --- the loop ------------------------------------------------------------------------------------------------


def test_a_valid_first_candidate_is_accepted_as_it_is() -> None:
    result = align(pour_inputs(), AlignConfig(symmetry="none"))
    assert result.valid and result.accepted == 0 and len(result.candidates) == 1
    assert_pose_close(result.T_motion, pour_motion(), atol_m=1e-9, atol_deg=1e-6)


def test_resampling_finds_a_valid_keyframe_around_the_blamed_point() -> None:
    good = pour_inputs()
    off = dataclasses.replace(good.pi_demo, origin=good.pi_demo.origin + np.array([0.055, 0.0, 0.0]))
    result = align(pour_inputs(pi_demo=off), AlignConfig(symmetry="none"))
    first = result.candidates[0]
    assert not first.verdict.valid and first.verdict.blamed == "point"
    assert result.valid and result.accepted == len(result.candidates) - 1 > 0
    assert result.candidates[1].primitive == "point"
    found = result.pi_func.origin
    assert np.linalg.norm(found - off.origin) <= Spread().point_m + 1e-9
    assert np.linalg.norm(found[:2]) <= BOWL_R
    np.testing.assert_allclose(result.pi_func.v, off.v, atol=1e-9)  # the axis was not at fault


def test_resampling_turns_a_blamed_axis() -> None:
    good = pour_inputs()
    # the demo's mug tipped back 60 degrees: its function axis points nearly level, out of the bowl
    T = _about_lip(so3.exp(np.radians(60.0) * np.array([0.0, 1.0, 0.0])))
    shallow = function_frame(good.q_func, good.q_grasp, good.q_center).transformed(T)
    assert shallow.v[2] > -0.17
    result = align(pour_inputs(pi_demo=shallow), AlignConfig(symmetry="none", spread=Spread(axis_deg=45.0)))
    assert result.candidates[0].verdict.blamed == "axis"
    assert result.valid and result.candidates[result.accepted].primitive == "axis"


def test_an_exhausted_budget_keeps_the_best_candidate_and_says_it_is_invalid() -> None:
    good = pour_inputs()
    far = dataclasses.replace(good.pi_demo, origin=good.pi_demo.origin + np.array([0.5, 0.0, 0.0]))
    result = align(pour_inputs(pi_demo=far), AlignConfig(symmetry="none", budget=5))
    assert not result.valid and len(result.candidates) == 5
    best = max(c.verdict.score for c in result.candidates)
    assert result.candidates[result.accepted].verdict.score == best


def test_alignment_is_deterministic() -> None:
    good = pour_inputs()
    off = dataclasses.replace(good.pi_demo, origin=good.pi_demo.origin + np.array([-0.07, 0.02, 0.0]))
    a, b = (align(pour_inputs(pi_demo=off), AlignConfig(symmetry="none", seed=4)) for _ in range(2))
    assert [c.primitive for c in a.candidates] == [c.primitive for c in b.candidates]
    for ca, cb in zip(a.candidates, b.candidates, strict=True):
        np.testing.assert_array_equal(ca.T_motion, cb.T_motion)
    other = align(pour_inputs(pi_demo=off), AlignConfig(symmetry="none", seed=5))
    assert len(a.candidates) > 1 and not np.array_equal(
        a.candidates[1].T_motion, other.candidates[1].T_motion
    )


# --- symmetry ------------------------------------------------------------------------------------------------


def test_symmetry_of_a_bowl_is_of_revolution_and_of_a_board_two_fold() -> None:
    order, axis = target_symmetry(bowl_points())
    assert order == REVOLUTION and np.linalg.norm(axis) < 1e-3
    assert target_symmetry(box_points())[0] == 2
    assert target_symmetry(box_points(), "cut")[0] == 2
    assert target_symmetry(box_points(), "pound")[0] == REVOLUTION  # a nail in a block: struck at one point


def test_a_bowl_off_its_frames_origin_has_its_axis_where_its_rim_is() -> None:
    """One view's target frame may sit centimetres off a bowl's axis: the axis is the rim's centre."""
    shifted = bowl_points() + np.array([0.04, -0.03, 0.0])
    order, axis = target_symmetry(shifted[shifted[:, 1] > -0.05])  # the near half of the wall unseen
    assert order == REVOLUTION
    np.testing.assert_allclose(axis, [0.04, -0.03], atol=2e-3)


def test_repositioning_turns_the_hand_side_toward_the_test_tool() -> None:
    R = repositioning(REVOLUTION, np.array([1.0, 0.0, 0.0]), np.array([0.0, 2.0, 0.5]))
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)
    R2 = repositioning(2, np.array([1.0, 0.0, 0.0]), np.array([-1.0, 0.3, 0.0]))
    np.testing.assert_allclose(R2 @ [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(repositioning(2, np.array([1.0, 0, 0]), np.array([0.8, -0.6, 0])), np.eye(3))
    np.testing.assert_allclose(repositioning(1, np.array([1.0, 0, 0]), np.array([-1.0, 0, 0])), np.eye(3))


def test_hand_side_reads_the_function_points_side_then_the_tools_tilt() -> None:
    off = FunctionFrame(
        np.array([0.0, -0.05, 0.0]), _unit([1, 0, -1]), _unit([-1, 0, 1]), np.array([0, 1.0, 0])
    )
    np.testing.assert_allclose(hand_side(off, np.zeros(2)), [0.0, -1.0, 0.0])
    np.testing.assert_allclose(hand_side(off, np.array([0.0, -0.05])), [-1.0, 0.0, 0.0])  # on the axis
    on = dataclasses.replace(off, origin=np.zeros(3))
    np.testing.assert_allclose(hand_side(on, np.zeros(2)), [-1.0, 0.0, 0.0])
    upright = FunctionFrame(np.zeros(3), np.array([0, 0, -1.0]), np.array([0, 0, 1.0]), np.array([0, 1.0, 0]))
    np.testing.assert_allclose(hand_side(upright, np.zeros(2)), np.zeros(3))


def test_symmetry_repositioning_brings_the_demo_to_the_test_tools_side() -> None:
    """The demo poured from the far side (-x, its handle at -x); the test mug rests at +x: the keyframe is
    turned half a turn about the bowl's axis, and the tool's motion is the one from its own side."""
    good = pour_inputs()
    half = se3.make(so3.exp(np.array([0.0, 0.0, np.pi])), np.zeros(3))
    far_side = good.pi_demo.transformed(half)
    result = align(pour_inputs(pi_demo=far_side))
    assert result.order == REVOLUTION
    np.testing.assert_allclose(result.R_sym, half[:3, :3], atol=1e-9)
    assert result.valid and result.accepted == 0
    assert_pose_close(result.T_motion, pour_motion(), atol_m=1e-9, atol_deg=1e-6)
    kept = align(pour_inputs(pi_demo=far_side), AlignConfig(symmetry="none"))
    assert kept.candidates[0].frame.origin[0] < 0 and not np.allclose(kept.T_motion, pour_motion())


def test_a_blame_that_resampling_cannot_mend_moves_on_to_the_next_primitive() -> None:
    """An evaluator that always blames the plane but is content only once the axis has turned: after
    ``patience`` plane candidates the loop tries the point, then the axis, which mends it."""
    initial_v = pour_inputs().pi_demo.v

    def evaluator() -> object:
        def judge(state: KeyframeState) -> Verdict:
            turned = np.degrees(np.arccos(np.clip(state.frame.v @ initial_v, -1, 1))) > 1.0
            return Verdict(True, "ok") if turned else Verdict(False, "turn it", "plane", 0.5)

        return judge

    backends.register("keyframe_evaluator", "axis-only", evaluator)
    try:
        result = align(pour_inputs(), AlignConfig(evaluator="axis-only", symmetry="none", patience=4))
    finally:
        backends.unregister("keyframe_evaluator", "axis-only")
    assert [c.primitive for c in result.candidates] == ["initial"] + ["plane"] * 4 + ["point"] * 4 + ["axis"]
    assert result.valid and result.accepted == 9


def _roll_deg(frame: FunctionFrame, demo: FunctionFrame) -> float:
    """How far (degrees) ``frame``'s normal is turned about the demo's axis from the demo's normal."""
    v = np.asarray(demo.v, float)
    return float(np.degrees(np.arctan2(np.cross(demo.n, frame.n) @ v, np.asarray(demo.n) @ frame.n)))


def test_a_roll_150_degrees_from_the_demos_is_found() -> None:
    """A straight tool's demo normal says little about its roll: an evaluator content only with the normal
    150 +- 20 degrees about the axis from the demo's (with a flat score, so no progress to follow) is met within
    the default budget, at the sweep's roll nearest the demo's (135, not 150 or 165). A +-45 degree spread,
    widened at most threefold (+-135) in 64 candidates, did not reach it."""
    demo = pour_inputs().pi_demo

    def evaluator() -> object:
        def judge(state: KeyframeState) -> Verdict:
            off = abs(_roll_deg(state.frame, demo) - 150.0)
            return Verdict(True, "ok") if off <= 20.0 + 1e-9 else Verdict(False, "roll it", "plane", 0.5)

        return judge

    backends.register("keyframe_evaluator", "roll-150", evaluator)
    try:
        result = align(pour_inputs(), AlignConfig(evaluator="roll-150", symmetry="none"))
    finally:
        backends.unregister("keyframe_evaluator", "roll-150")
    assert result.valid and result.candidates[result.accepted].primitive == "plane"
    assert _roll_deg(result.pi_func, demo) == pytest.approx(135.0, abs=1e-6)
    np.testing.assert_allclose(result.pi_func.v, demo.v, atol=1e-9)


def test_the_keyframe_follows_the_bowls_axis_not_the_frames_origin() -> None:
    """The scene's target frame sits 4 cm off the bowl's axis (the demo's did not): the keyframe moves with
    the axis, and is still valid."""
    offset = np.array([0.04, 0.0, 0.0])
    result = align(pour_inputs(target_points=bowl_points() + offset, demo_target_points=bowl_points()))
    np.testing.assert_allclose(result.R_sym, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(
        result.candidates[0].frame.origin, pour_inputs().pi_demo.origin + offset, atol=2e-3
    )
    assert result.valid


# --- pound and cut: the function point on the target ------------------------------------------------------------

#: A nail in a block (box top at z 0.03, 551 points): its head, 5 points 2.5 cm above the block at (0.05, 0.02).
NAIL_XY = np.array([0.05, 0.02])
NAIL_TOP = 0.055


def _nail_block() -> np.ndarray:
    head = np.array(
        [[*(NAIL_XY + d), NAIL_TOP - 0.001 * i] for i, d in enumerate(0.002 * np.eye(2)[[0, 1, 0, 1, 0]])]
    )
    return np.concatenate([box_points(), head])


def _face_at(q: np.ndarray) -> KeyframeState:
    """A mallet face at q (3,), pointing down, its head and handle above it."""
    grasp, centre = q + np.array([0.0, -0.1, 0.02]), q + np.array([0.0, -0.05, 0.02])
    frame = function_frame(q, grasp, centre)
    a = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    face = q + 0.015 * np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
    handle = q + np.stack([np.zeros(10), np.linspace(-0.12, 0.0, 10), np.full(10, 0.02)], axis=1)
    tool = np.concatenate([face, face + np.array([0.0, 0.0, 0.04]), handle])
    inputs = pour_inputs()
    return KeyframeState(
        "pound",
        frame,
        centre,
        tool,
        _nail_block(),
        inputs.K,
        inputs.image_size,
        inputs.T_cam_from_target,
    )


def test_the_highest_part_is_the_nails_head_not_the_blocks_top() -> None:
    shape = TargetShape.of(_nail_block())
    assert np.linalg.norm(shape.peak_xy - NAIL_XY) < 0.003
    assert abs(shape.peak_z - NAIL_TOP) < 0.003
    assert shape.top_z < 0.031  # the 99th percentile is the block's top: the five head points escape it


def test_pound_accepts_the_face_on_the_nails_head_and_rejects_it_beside_the_nail() -> None:
    on = GeometricEvaluator()(_face_at(np.array([*NAIL_XY, NAIL_TOP - 0.005])))
    assert on.valid, on.reason
    beside = GeometricEvaluator()(_face_at(np.array([NAIL_XY[0] + 0.017, NAIL_XY[1], 0.035])))
    assert not beside.valid and beside.blamed == "point" and "highest part" in beside.reason


def test_the_point_goal_of_pound_lies_on_the_nails_head_and_of_cut_in_the_blocks_top() -> None:
    demo = _nail_block() - np.array([0.0, 0.0, 0.01])  # the demo's nail stands 1 cm lower in its frame
    q = goal_point("pound", np.array([0.0, -0.03, NAIL_TOP - 0.015]), _nail_block(), demo)
    np.testing.assert_allclose(q, [*NAIL_XY, NAIL_TOP - 0.005], atol=2e-3)
    q = goal_point("cut", np.array([0.3, 0.0, -0.05]), box_points(), box_points())
    rule, shape = RULES["cut"], TargetShape.of(box_points())
    margin = (rule.above_hi_m - rule.above_lo_m) / 4.0  # clear of the band's edge
    assert np.all(q[:2] <= shape.top_hi) and q[2] == pytest.approx(shape.top_z + rule.above_lo_m + margin)
    pour = np.array([0.3, 0.0, -0.05])
    np.testing.assert_array_equal(goal_point("pour", pour, bowl_points(), bowl_points()), pour)


def test_cut_rejects_a_leaning_blade_and_blames_the_plane() -> None:
    """A blade 8 cm long and 4 cm tall with its edge on the block's top: upright it passes the plane check,
    turned 60 degrees about its length it is blamed on the plane."""
    x, z = np.meshgrid(np.linspace(-0.04, 0.04, 17), np.linspace(0.0, 0.04, 9))
    blade = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    q = np.array([0.0, 0.0, 0.025])
    inputs = pour_inputs()
    rule, shape = RULES["cut"], TargetShape.of(box_points())

    def state(R: np.ndarray) -> KeyframeState:
        pts = q + blade @ R.T
        frame = function_frame(q, q + R @ [0.1, 0.0, 0.02], q + R @ [0.05, 0.0, 0.02])
        return KeyframeState(
            "cut",
            frame,
            frame.origin,
            pts,
            box_points(),
            inputs.K,
            inputs.image_size,
            inputs.T_cam_from_target,
        )

    assert check_plane(rule, shape, state(np.eye(3))) == PASS
    why, short = check_plane(rule, shape, state(so3.exp(np.radians(60.0) * np.array([1.0, 0.0, 0.0]))))
    assert "leans 60 deg" in why and short > 0

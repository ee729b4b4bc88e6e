"""Stage 2b, function keyframe alignment (paper section 3.3, appendices B and C): from the test tool's
keypoints K_R^0 and the demo's function frame at t_f to Pi_init = Pi_R^0 and Pi_func = Pi_R^{t_f}, both in
the scene's target frame.

Steps: Pi_R^0 from K_R^0 (:func:`mftool.geometry.function_frame.function_frame`, its normal of the same kind
as the demo's frame at t_f: u x v, or extract's side fallback, the tool's middle principal axis); the goal Pi_H^{t_f}, turned by the target's symmetry so the
tool approaches from its own side (:mod:`.symmetry`), its point put on the scene target's function region
where the function's rule says so (:func:`goal_point`: pound, cut); the three primitives composed into a first candidate
(:mod:`.primitives`); then the refinement loop: the evaluator (backend kind ``keyframe_evaluator``, default
:class:`.evaluate.GeometricEvaluator`) judges each candidate and blames a primitive, and the next candidate
resamples that primitive around the initial goal (point and axis uniformly, a seeded rng; the plane's roll
over the full turn about the axis, nearest the demo's roll first, :func:`.primitives.roll_deg`; after
``patience`` candidates without progress the next primitive, then all three again in a wider spread), until one is valid or
``budget`` candidates have been tried. Without a valid one the best-scoring candidate is kept and
:attr:`Alignment.valid` is False.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from mftool import backends
from mftool.errors import ConfigError, InputError
from mftool.functions import FUNCTIONS
from mftool.geometry import pinhole, se3
from mftool.geometry.function_frame import NORMAL_UXV, FunctionFrame, function_frame
from mftool.geometry.target_frame import principal_axes
from mftool.stages.align.evaluate import RULES, KeyframeState, TargetShape, Verdict, region_point
from mftool.stages.align.primitives import PRIMITIVES, Goal, Spread, compose, resample
from mftool.stages.align.symmetry import REVOLUTION, hand_side, repositioning, target_symmetry, top_xy

DEFAULT_EVALUATOR = "geometric"
#: --symmetry: "auto" reads the target's symmetry off its points, "none" turns nothing, "revolution" or an
#: order (2, 3, ...) says it.
SYMMETRY_CHOICES = ("auto", "none", "revolution")


@dataclass(frozen=True)
class AlignConfig:
    """Options of ``mftool align``: the ``evaluator`` (a backend of kind ``keyframe_evaluator``), the most
    candidates tried (``budget``, the first included), the resampling ``seed`` and ``spread``, the target's
    ``symmetry`` (see SYMMETRY_CHOICES), and the ``patience``: after that many candidates without progress
    the loop resamples the next primitive instead of the blamed one (a tool reaching below its working face
    may be tilted, not turned), and after trying all three so the spread widens by one more time itself."""

    evaluator: str = DEFAULT_EVALUATOR
    budget: int = 64
    seed: int = 0
    spread: Spread = field(default_factory=Spread)
    symmetry: str = "auto"
    patience: int = 8


@dataclass(frozen=True)
class AlignInputs:
    """What align needs, points in the scene's target frame unless said otherwise.

    ``function`` and ``t_f`` (a demo frame index) of the demo's step; ``q_func``, ``q_grasp``, ``q_center``
    (3,) K_R^0; ``pi_demo`` the demo's Pi_H^{t_f} and ``pi_demo0`` its Pi_H^0 (fields (3,), the demo's
    target frame; Pi_H^0 fixes the sign of a side-axis normal, see :func:`rest_sign`); ``tool_points``
    (P, 3) and ``target_points`` (Q, 3) of the scene; the camera's ``K`` (3, 3), ``image_size`` (width,
    height) and ``T_cam_from_target`` (4, 4); the demo's target points ``demo_target_points`` (Q', 3) in its
    target frame, where the demo target's symmetry axis is read (None: at that frame's origin)."""

    function: str
    t_f: int
    q_func: np.ndarray
    q_grasp: np.ndarray
    q_center: np.ndarray
    pi_demo: FunctionFrame
    pi_demo0: FunctionFrame
    tool_points: np.ndarray
    target_points: np.ndarray
    K: pinhole.Intrinsics
    image_size: tuple[int, int]
    T_cam_from_target: np.ndarray
    demo_target_points: np.ndarray | None = None


@dataclass(frozen=True)
class Candidate:
    """One keyframe tried: its ``index``, the ``primitive`` it resampled ("initial" for the first), its
    ``goal``, the tool's motion from rest ``T_motion`` (4, 4), the resulting Pi_func ``frame`` and the
    evaluator's ``verdict``."""

    index: int
    primitive: str
    goal: Goal
    T_motion: np.ndarray
    frame: FunctionFrame
    verdict: Verdict


@dataclass(frozen=True)
class Alignment:
    """What align found: ``pi_init`` (Pi_R^0), the ``candidates`` in the order tried, the ``accepted`` one's
    index (the first valid, else the best-scoring), whether it is ``valid``, the target's symmetry
    ``order`` (0: of revolution) and the ``R_sym`` (3, 3) applied, and ``answers`` (step, backend, request,
    answer) of an evaluator that gave them."""

    function: str
    t_f: int
    pi_init: FunctionFrame
    candidates: list[Candidate]
    accepted: int
    valid: bool
    order: int
    R_sym: np.ndarray
    answers: list[tuple[str, str, dict, object]]

    @property
    def pi_func(self) -> FunctionFrame:
        return self.candidates[self.accepted].frame

    @property
    def T_motion(self) -> np.ndarray:
        """The test tool's rigid motion (4, 4) from rest to the keyframe, target frame."""
        return self.candidates[self.accepted].T_motion


def rest_sign(frame: FunctionFrame) -> float:
    """+1 or -1: the sign that makes a side-axis normal n of a tool at rest (fields (3,), z up) physical:
    pointing up where it stands within 60 degrees of vertical, else to the left of the function axis
    ((v x n) . z > 0). A principal axis has no sign of its own, so two tools' side axes agree only so. A u x v
    normal keeps its sign (+1): the grasp fixes it."""
    if str(frame.normal_source) == NORMAL_UXV:
        return 1.0
    n, v = np.asarray(frame.n, float), np.asarray(frame.v, float)
    w = n[2] if abs(n[2]) >= 0.5 else np.cross(v, n)[2]
    return -1.0 if w < 0 else 1.0


def _signed(frame: FunctionFrame, sign: float) -> FunctionFrame:
    return frame if sign > 0 else dataclasses.replace(frame, n=-np.asarray(frame.n, float))


def keyframe_state(inputs: AlignInputs, pi_init: FunctionFrame, T: np.ndarray) -> KeyframeState:
    """The state an evaluator judges when the scene's tool moves by ``T`` (4, 4) from rest: ``pi_init``,
    q_center and the tool's points moved by it, beside the target and the camera of ``inputs``."""
    return KeyframeState(
        function=inputs.function,
        frame=pi_init.transformed(T),
        center=se3.apply(T, inputs.q_center),
        tool_points=se3.apply(T, np.asarray(inputs.tool_points, dtype=float).reshape(-1, 3)),
        target_points=np.asarray(inputs.target_points, dtype=float).reshape(-1, 3),
        K=pinhole.camera(inputs.K),
        image_size=inputs.image_size,
        T_cam_from_target=np.asarray(inputs.T_cam_from_target, dtype=float),
    )


def initial_frame(
    q_func: np.ndarray,
    q_grasp: np.ndarray,
    q_center: np.ndarray,
    tool_points: np.ndarray,
    normal: str = NORMAL_UXV,
) -> FunctionFrame:
    """Pi_R^0 from K_R^0 (each (3,)) whose normal is of the kind ``normal`` names, as the demo's frame says
    (its ``normal_source``): u x v (extract's side fallback only where u and v are collinear to 1e-9), or the
    side fallback, the middle principal axis of the tool's points (P, 3), as extract uses it for a straight
    tool, signed by :func:`rest_sign`. The plane primitive aligns two normals, so they must be of one kind: a
    straight test tool aligned to a mug's u x v would otherwise be turned about v by wherever its own
    fallback axis lies."""
    _, axes, _ = principal_axes(tool_points)
    always = 180.0  # uv_angle_deg is at most 90: the fallback everywhere
    min_angle = 1e-7 if normal == NORMAL_UXV else always
    try:
        frame = function_frame(q_func, q_grasp, q_center, side=axes[:, 1], min_angle_deg=min_angle)
    except ValueError as exc:
        raise InputError(f"Pi_R^0 from /transfer/keypoints: {exc}") from None
    return _signed(frame, rest_sign(frame))


def _symmetry(config: AlignConfig, target_points: np.ndarray, function: str) -> tuple[int, np.ndarray]:
    """The target's symmetry order and its axis (2,) (:func:`.symmetry.target_symmetry`), the order as
    ``config.symmetry`` says."""
    found, axis = target_symmetry(target_points, function)
    if config.symmetry == "auto":
        return found, axis
    if config.symmetry == "none":
        return 1, axis
    if config.symmetry == "revolution":
        return REVOLUTION, axis if found == REVOLUTION else np.median(top_xy(target_points), axis=0)
    if config.symmetry.isdigit() and int(config.symmetry) >= 1:
        return int(config.symmetry), axis
    raise InputError(
        f"--symmetry {config.symmetry!r}: expected one of {', '.join(SYMMETRY_CHOICES)} or an order"
    )


def _about_axes(R: np.ndarray, demo_axis: np.ndarray, scene_axis: np.ndarray) -> np.ndarray:
    """The motion (4, 4) taking the demo target's vertical axis at ``demo_axis`` (2,) onto the scene
    target's at ``scene_axis`` (2,), turned by R (3, 3) about it."""
    a, b = np.array([*demo_axis, 0.0]), np.array([*scene_axis, 0.0])
    return se3.make(R, b - R @ a)


def goal_point(
    function: str, point: np.ndarray, target_points: np.ndarray, demo_target_points: np.ndarray | None
) -> np.ndarray:
    """The point primitive's goal (3,) for the demo's p_func^{t_f} ``point`` (3,), carried into the scene's
    target frame: for a function whose rule places it (:attr:`.evaluate.Rule.place`), its height above the
    demo target's top (or highest part) kept above the scene target's (points (Q', 3), (Q, 3)), and the
    point then moved onto the function's region of the scene target (:func:`.evaluate.region_point`); else
    as it is."""
    rule = RULES[function]
    q = np.asarray(point, dtype=float).reshape(3)
    if not rule.place:
        return q
    scene = TargetShape.of(target_points)
    if demo_target_points is not None and len(demo_target_points) >= 3:
        demo = TargetShape.of(np.asarray(demo_target_points, dtype=float).reshape(-1, 3))
        q = q + np.array([0.0, 0.0, scene.height(rule) - demo.height(rule)])
    return region_point(rule, scene, q)


def _progress(new: Verdict, old: Verdict) -> bool:
    """Whether a candidate is a better place to resample from: nearer valid, or as near with the fault moved
    to another primitive."""
    return new.score > old.score or (new.score == old.score and new.blamed != old.blamed)


def align(inputs: AlignInputs, config: AlignConfig | None = None) -> Alignment:
    """Run function keyframe alignment on ``inputs``."""
    config = config or AlignConfig()
    if inputs.function not in FUNCTIONS:
        raise InputError(f"unknown function {inputs.function!r}; known: {', '.join(FUNCTIONS)}")
    if config.budget < 1 or config.patience < 1:
        raise InputError(f"--budget {config.budget}, patience {config.patience}: each at least 1")
    tool_points = np.asarray(inputs.tool_points, dtype=float).reshape(-1, 3)
    target_points = np.asarray(inputs.target_points, dtype=float).reshape(-1, 3)
    for what, pts in (("tool", tool_points), ("target", target_points)):
        if len(pts) < 3:
            raise InputError(f"/transfer/points: {len(pts)} {what} points; align needs at least 3")
    normal = str(inputs.pi_demo.normal_source)
    pi_init = initial_frame(inputs.q_func, inputs.q_grasp, inputs.q_center, tool_points, normal)
    order, axis = _symmetry(config, target_points, inputs.function)
    demo_axis = np.zeros(2)
    if order != 1 and inputs.demo_target_points is not None and len(inputs.demo_target_points) >= 3:
        demo_order, found = _symmetry(config, np.asarray(inputs.demo_target_points, float), inputs.function)
        demo_axis = found if demo_order == order else demo_axis
    test_side = np.asarray(inputs.q_func, float) - np.array([*axis, 0.0])
    R_sym = repositioning(order, hand_side(inputs.pi_demo, demo_axis), test_side)
    T_sym = _about_axes(R_sym, demo_axis, axis) if order != 1 else np.eye(4)
    first = Goal.of(_signed(inputs.pi_demo, rest_sign(inputs.pi_demo0))).moved(T_sym)
    point = goal_point(inputs.function, first.point, target_points, inputs.demo_target_points)
    first = dataclasses.replace(first, point=point)
    evaluator = backends.create("keyframe_evaluator", config.evaluator)
    rng = np.random.default_rng(config.seed)
    answers: list[tuple[str, str, dict, object]] = []

    def judge(index: int, primitive: str, goal: Goal) -> Candidate:
        T, frame = compose(pi_init, goal)
        verdict = evaluator(keyframe_state(inputs, pi_init, T))
        if not verdict.valid and verdict.blamed not in PRIMITIVES:
            raise ConfigError(
                f"keyframe evaluator {config.evaluator!r} blamed {verdict.blamed!r} for candidate {index}; "
                f"an invalid verdict must blame one of {', '.join(PRIMITIVES)}"
            )
        answer = getattr(evaluator, "answer", None)
        if answer is not None:
            request = {"candidate": index, "function": inputs.function, "primitive": primitive}
            answers.append(("keyframe_evaluator", config.evaluator, request, answer))
        return Candidate(index, primitive, goal, T, frame, verdict)

    candidates = [judge(0, "initial", first)]
    current, stale = candidates[0], 0
    drawn = dict.fromkeys(PRIMITIVES, 0)
    while not candidates[-1].verdict.valid and len(candidates) < config.budget:
        turn, widen = divmod(stale // config.patience, len(PRIMITIVES))[::-1]
        primitive = PRIMITIVES[(PRIMITIVES.index(current.verdict.blamed) + turn) % len(PRIMITIVES)]
        spread = config.spread.widened(1.0 + widen)
        goal = resample(current.goal, first, primitive, spread, rng, drawn[primitive])
        drawn[primitive] += 1
        cand = judge(len(candidates), primitive, goal)
        candidates.append(cand)
        stale += 1
        if _progress(cand.verdict, current.verdict):
            current, stale = cand, 0
    valid = candidates[-1].verdict.valid
    accepted = (
        candidates[-1].index if valid else max(candidates, key=lambda c: (c.verdict.score, -c.index)).index
    )
    return Alignment(
        function=inputs.function,
        t_f=int(inputs.t_f),
        pi_init=pi_init,
        candidates=candidates,
        accepted=accepted,
        valid=valid,
        order=order,
        R_sym=R_sym,
        answers=answers,
    )

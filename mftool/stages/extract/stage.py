"""Stage 1, function-centric extraction (paper section 3.2): from one RGB-D human video to the function plan,
the functional keypoints K_H^t = [p_func, p_grasp, p_center] and the function frames Pi_H^t, all in the target
object's frame (appendix B).

``extract`` is a function of typed inputs (a :class:`Video`, the task's functions, optional first-frame masks)
to a typed :class:`Extraction`; :mod:`mftool.stages.extract.log` reads those inputs from a log and writes the
result's channels. Steps, in order: segmentation (given masks, or from depth), the support plane and the target
frame, hands and tool tracking in one pass over the video, the evidence curves and the function plan, then the
keypoints at the keyframes, carried to every frame by the tool's motion, and the function frames.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from mftool import backends
from mftool.backends.hand import Hand2D
from mftool.errors import InputError
from mftool.functions import FUNCTIONS
from mftool.geometry import pinhole, se3
from mftool.geometry.function_frame import FunctionFrame, function_frame
from mftool.geometry.target_frame import principal_axes
from mftool.perception import hands as hand_est
from mftool.perception.hands import Hand
from mftool.perception.keyframes import Evidence, FunctionStep, evidence_curves
from mftool.perception.keypoints import (
    Keypoint,
    carry,
    center_point,
    contact_points,
    grasp_point,
    grip_frame,
)
from mftool.perception.segment import SupportPlane, auto_masks, fit_support_plane, scene_clouds
from mftool.perception.track import TrackConfig, TrackStep

Progress = Callable[[Iterable, int], Iterable]
DEFAULT_TRACKER = "klt-icp"


def no_progress(items: Iterable, total: int) -> Iterable:
    """The default ``progress``: the items as they are (the CLI passes a progress bar)."""
    return items


@dataclass(frozen=True)
class Frame:
    """One video frame: ``rgb`` (H, W, 3) uint8, ``depth_m`` (H, W) float32 metres (0 = invalid), its time,
    and the hands the recording already carries (empty when it has none)."""

    index: int
    t_ns: int
    rgb: np.ndarray
    depth_m: np.ndarray
    hands: tuple[Hand, ...] = ()


class Video(Protocol):
    """An RGB-D video with camera ``K`` (a pinhole.Camera, or K (3, 3) without distortion); frames are streamed, and one may be read again."""

    K: pinhole.Intrinsics

    def __len__(self) -> int: ...

    def frames(self) -> Iterator[Frame]: ...

    def frame(self, index: int) -> Frame: ...

    def frames_at(self, indices: Sequence[int]) -> Iterator[Frame]:
        """The frames at ``indices`` (sorted, distinct), in one pass."""
        ...

    def times_s(self) -> np.ndarray:
        """(N,) each frame's time in seconds since the first."""
        ...

    def has_hands(self) -> bool:
        """Whether the recording carries hand keypoints (then no estimator runs)."""
        ...


@dataclass(frozen=True)
class ExtractConfig:
    """Options of ``mftool extract``.

    ``hand_backend``: the hand estimator used when the log has no /hand/keypoints (a name registered in
    :mod:`mftool.backends` under kind "hand", or "none" for the depth-and-motion fallback alone).
    ``tracker``: the tool tracker (kind "tracker"; the default follows image features, the hand's palm and the
    tool's depth, with ``track`` its options; a learned point tracker such as CoTracker fits as a plug-in).
    ``keyframes``, ``function_point``: the keyframe detector (default: the evidence curves; VideoCLIP in the
    paper) and the function point's finder (default: the tool-target geometry at t_f; a VLM in the paper).
    ``hand_radius_px``: half-width of the hand's silhouette around its bones, kept out of the tool's points.
    ``contact_radius_m``: how near the tool the non-tool foreground must come to count as the hand touching it.
    ``auto_mask_frames``: depth frames sampled to find the tool and target when the log has no /masks.
    ``grip_window_s``: how long after t_g (s) the grasp point may be read, where the grip is tightest
    (:func:`grip_frame`).
    """

    hand_backend: str = "mediapipe"
    tracker: str = DEFAULT_TRACKER
    keyframes: str = "evidence"
    function_point: str = "geometric"
    hand_radius_px: float = 9.0
    contact_radius_m: float = 0.012
    auto_mask_frames: int = 16
    grip_window_s: float = 0.5
    track: TrackConfig = field(default_factory=TrackConfig)


@dataclass(frozen=True)
class Extraction:
    """What extract found. Arrays of N frames; points and poses in the target frame unless said otherwise.

    ``T_cam_from_target`` (4, 4); ``M`` (N, 4, 4) the tool's motion since frame 0 (p_t = M_t p_0);
    ``track`` the tracker's per-frame state (motions in the camera frame, masks); ``p_func``, ``p_grasp``,
    ``p_center`` (N, 3) with their :class:`Keypoint` at the keyframe they were found at; ``frames`` the
    function frames Pi_H^t (batched, (N, 3) fields) and ``normal_source`` per frame; ``hands`` the hand used
    per frame (empty where none was found), whether extract estimated them (then they go on /hand/keypoints)
    and the estimator's raw answers per frame; ``backend_answers`` (step, backend, request, answer) of any other
    backend that gave one (both go on /extract/backend_answers).
    """

    functions: tuple[str, ...]
    T_cam_from_target: np.ndarray
    plane: SupportPlane
    masks0: dict[str, np.ndarray]
    track: list[TrackStep]
    M: np.ndarray
    evidence: Evidence
    plan: list[FunctionStep]
    p_func: np.ndarray
    p_grasp: np.ndarray
    p_center: np.ndarray
    keypoints: dict[str, Keypoint]
    frames: FunctionFrame
    normal_source: list[str]
    tool_points0: np.ndarray
    target_points: np.ndarray
    hands: list[tuple[Hand, ...]]
    hands_estimated: bool
    hand_answers: list[list[Hand2D]]
    backend_answers: list[tuple[str, str, dict, object]]


def _check_functions(functions: Sequence[str]) -> tuple[str, ...]:
    if not functions:
        raise InputError(
            "no function given: the task names none; pass --function (one of " + ", ".join(FUNCTIONS) + ")"
        )
    unknown = [f for f in functions if f not in FUNCTIONS]
    if unknown:
        raise InputError(f"unknown function {unknown[0]!r}; known: {', '.join(FUNCTIONS)}")
    return tuple(functions)


def _masks(video: Video, first: Frame, masks0: dict[str, np.ndarray] | None, config: ExtractConfig) -> dict:
    if masks0 is not None and {"tool", "target"} <= set(masks0):
        return masks0
    n = len(video)
    picks = sorted(
        {round(i * (n - 1) / max(config.auto_mask_frames - 1, 1)) for i in range(config.auto_mask_frames)}
    )
    depths = [f.depth_m for f in video.frames_at(picks)]
    plane = fit_support_plane(video.K, first.depth_m)
    found = auto_masks(video.K, depths, plane)
    return {**found, **(masks0 or {})}


def _hands_of(
    frame: Frame, estimator, K: pinhole.Intrinsics, source: str
) -> tuple[tuple[Hand, ...], list[Hand2D]]:
    """The frame's hands in 3-D, and the estimator's raw answer (empty without one)."""
    if estimator is None:
        return frame.hands, []
    found = list(estimator(frame.rgb))
    return tuple(hand_est.lifted(h, frame.depth_m, K, source=source) for h in found), found


def _exclude(hands: Sequence[Hand], shape: tuple[int, int], radius_px: float) -> np.ndarray | None:
    if not hands:
        return None
    return np.logical_or.reduce([hand_est.hand_mask(h.pixels, shape, radius_px) for h in hands])


def _nearest_hand(hands: Sequence[Hand], tool_points: np.ndarray) -> Hand | None:
    """The hand whose joints come nearest the tool's points (camera frame); None when no hand has joints."""
    best, best_d = None, np.inf
    for h in hands:
        d = hand_est.hand_distance(h.joints, tool_points)
        if d < best_d:
            best, best_d = h, d
    return best


def _answer(answers: list, step: str, backend: str, request: dict, instance: object) -> list:
    """``answers`` with ``instance``'s answer appended when it gave one (a learned backend's, for replay)."""
    answer = getattr(instance, "answer", None)
    if answer is not None:
        answers.append((step, backend, request, answer))
    return answers


def _function_point(
    video: Video,
    step: FunctionStep,
    tool_points: np.ndarray,
    target_points: np.ndarray,
    T_cam_from_target: np.ndarray,
    config: ExtractConfig,
    answers: list,
) -> Keypoint:
    finder = backends.create("function_point", config.function_point)
    frame = (
        video.frame(step.t_f) if getattr(finder, "needs_image", True) else None
    )  # a second pass over the log
    kp = finder(
        function=step.function,
        tool_points=tool_points,
        target_points=target_points,
        rgb=None if frame is None else frame.rgb,
        depth_m=None if frame is None else frame.depth_m,
        K=pinhole.camera(video.K),
        T_cam_from_target=T_cam_from_target,
    )
    _answer(
        answers, "function_point", config.function_point, {"function": step.function, "t_f": step.t_f}, finder
    )
    return kp


def extract(
    video: Video,
    functions: Sequence[str],
    masks0: dict[str, np.ndarray] | None = None,
    config: ExtractConfig | None = None,
    *,
    progress: Progress = no_progress,
) -> Extraction:
    """Run stage 1 on ``video`` for the task's ``functions``; ``masks0`` holds frame-0 masks by role (H, W)
    bool, or None to segment from depth."""
    config = config or ExtractConfig()
    functions = _check_functions(functions)
    K, n = pinhole.camera(video.K), len(video)
    if n < 3:
        raise InputError(f"the video has {n} frame(s); extract needs at least 3")
    frames = video.frames()
    first = next(frames)
    masks0 = _masks(video, first, masks0, config)
    tool0, target0 = masks0["tool"].astype(bool), masks0["target"].astype(bool)
    scene = scene_clouds(K, first.depth_m, tool0, target0)
    plane, T_cam_from_target = scene.plane, scene.T_cam_from_target
    T_tgt_from_cam = se3.inverse(T_cam_from_target)

    estimator = None
    if not video.has_hands() and config.hand_backend != "none":
        estimator = backends.create("hand", config.hand_backend)
    options = {"config": config.track} if config.tracker == DEFAULT_TRACKER else {}
    tracker = backends.create(
        "tracker", config.tracker, K=K, rgb0=first.rgb, depth0_m=first.depth_m, tool_mask0=tool0, **options
    )
    hands, hand_answers = [], []
    for frame in itertools.chain([first], progress(frames, n - 1)):
        found, answer = _hands_of(frame, estimator, K, config.hand_backend)
        hands.append(found)
        hand_answers.append(answer)
        if frame is first:
            continue
        near = _nearest_hand(hands[-1], se3.apply(tracker.last_pose, tracker.model_points))
        tracker.update(
            frame.rgb,
            frame.depth_m,
            exclude=_exclude(hands[-1], frame.depth_m.shape, config.hand_radius_px),
            hand=None if near is None else near.joints,
            hand_side=None if near is None else near.handedness,
        )
    track = tracker.finish()
    if len(track) != n:
        raise InputError(f"the video announced {n} frames but gave {len(track)}")

    M_cam = np.stack([s.M for s in track])
    M = T_tgt_from_cam @ M_cam @ T_cam_from_target
    tool_points0, target_points, floor_m = scene.tool_points, scene.target_points, scene.floor_m
    used = [_nearest_hand(h, se3.apply(M_cam[i], tracker.model_points)) for i, h in enumerate(hands)]
    hand_joints = [None if h is None else se3.apply(T_tgt_from_cam, h.joints) for h in used]
    evidence = evidence_curves(
        np.asarray(video.times_s(), float), M, tool_points0, target_points, hand_joints
    )
    keyframer = backends.create("keyframes", config.keyframes)
    reliable = np.array([s.status != "bridged" for s in track])
    plan = keyframer(evidence, functions, reliable=reliable, video=video)
    answers = _answer([], "keyframes", config.keyframes, {"functions": list(functions)}, keyframer)
    if not plan:
        raise InputError("no function step found: the tool never moved with the hand toward the target")

    step = plan[0]
    tool_at = lambda t: se3.apply(M[t], tool_points0)  # noqa: E731
    times = np.asarray(video.times_s(), float)
    t_grip = grip_frame(step.t_g, step.t_f, times, hand_joints, tool_at, config.grip_window_s)
    contact = None
    held = hand_joints[t_grip]
    if held is None or not np.isfinite(held).all():
        g = video.frame(t_grip)
        other = ~track[t_grip].mask & ~target0
        fg, _ = pinhole.depth_points(K, g.depth_m, other)
        fg = se3.apply(T_tgt_from_cam, fg)
        fg = fg[fg[:, 2] > float(np.min(target_points[:, 2]))]  # above the support, not the table itself
        contact = contact_points(tool_at(t_grip), fg, config.contact_radius_m)
    kp = {
        "p_center": center_point(tool_points0, up=np.array([0.0, 0.0, 1.0]), floor_m=floor_m),
        "p_grasp": grasp_point(tool_at(t_grip), hand_joints[t_grip], contact, t_g=t_grip),
        "p_func": _function_point(
            video, step, tool_at(step.t_f), target_points, T_cam_from_target, config, answers
        ),
    }
    at = {"p_center": 0, "p_grasp": t_grip, "p_func": step.t_f}
    carried = {k: carry(kp[k].p, M, at[k]) for k in kp}
    _, axes, _ = principal_axes(tool_points0)
    side = se3.rotate(M, np.broadcast_to(axes[:, 1], (n, 3)))
    try:
        frames_pi = function_frame(carried["p_func"], carried["p_grasp"], carried["p_center"], side=side)
    except ValueError as exc:
        raise InputError(
            f"function frame of step {step.function} (t_g {step.t_g}, t_f {step.t_f}): {exc}"
        ) from None
    return Extraction(
        functions=functions,
        T_cam_from_target=T_cam_from_target,
        plane=plane,
        masks0=masks0,
        track=track,
        M=M,
        evidence=evidence,
        plan=plan,
        p_func=carried["p_func"],
        p_grasp=carried["p_grasp"],
        p_center=carried["p_center"],
        keypoints=kp,
        frames=frames_pi,
        normal_source=[str(x) for x in np.broadcast_to(frames_pi.normal_source, (n,))],
        tool_points0=tool_points0,
        target_points=target_points,
        hands=hands,
        hands_estimated=estimator is not None,
        hand_answers=hand_answers,
        backend_answers=answers,
    )

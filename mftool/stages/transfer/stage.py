"""Stage 2a, functional keypoint transfer (paper section 3.3, appendix B, algorithm 1): from the demo's
K_H^0 = [p_func, p_grasp, p_center] on the demo tool to K_R^0 = [q_func, q_grasp, q_center] on the test tool
of the robot's scene, in the scene's target frame.

``transfer`` is a function of typed inputs (the demo's tool and keypoints at frame 0, the scene's one RGB-D
view and masks) to a typed :class:`Transfer`; :mod:`mftool.stages.transfer.log` reads them from an extract log
and a scene log and writes the result's channels. Steps, as algorithm 1 has them: the scene's target frame
and clouds (built as extract builds the demo's), then for q_func and q_grasp a coarse region (a "region"
backend, a VLM in the paper; none by default) and the fine point transfer (a "keypoint_transfer" backend,
dense semantic correspondence in the paper; by default the geometric one of
:mod:`mftool.perception.correspondence`), and q_center, the 3D bounding-box centre of the test tool's points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mftool import backends
from mftool.errors import InputError
from mftool.functions import FUNCTIONS
from mftool.geometry import pinhole
from mftool.perception.correspondence import ToolView
from mftool.perception.footprint import completed
from mftool.perception.keypoints import Keypoint, center_point
from mftool.perception.refine_mask import refine_mask
from mftool.perception.segment import fit_support_plane, scene_clouds

#: The keypoints algorithm 1 transfers, and the one it computes on the test tool itself.
TRANSFERRED = ("func", "grasp")
NO_REGION = "none"
#: q_func and q_grasp nearer than this (m) give no function frame (Pi_R^0 needs the direction between them).
MIN_APART_M = 0.01


@dataclass(frozen=True)
class TransferConfig:
    """Options of ``mftool transfer``.

    ``correspondence``: the fine point transfer, a backend of kind "keypoint_transfer" (default "geometric";
    SD-DINO or DINOv2 features in the paper). ``region``: the coarse region proposer, a backend of kind
    "region" (a VLM prompted with the demo keypoints in the paper), or "none" to search the whole tool.
    """

    correspondence: str = "geometric"
    region: str = NO_REGION


@dataclass(frozen=True)
class DemoTool:
    """What the extract log says of the demo tool at frame 0: the ``function`` of its first step, the
    keypoints ``p_func``, ``p_grasp``, ``p_center`` (3,) in the demo's target frame, and its ``view``."""

    function: str
    keypoints: dict[str, np.ndarray]
    view: ToolView


@dataclass(frozen=True)
class Scene:
    """The robot's test scene: one frame's ``rgb`` (H, W, 3) uint8 and ``depth_m`` (H, W) (0 = invalid), the
    pinhole ``K`` (3, 3), the frame-0 ``masks`` by role ("tool", "target": (H, W) bool) and the functions its
    task names (empty when it names none)."""

    rgb: np.ndarray
    depth_m: np.ndarray
    K: pinhole.Intrinsics
    masks: dict[str, np.ndarray]
    functions: tuple[str, ...] = ()


@dataclass(frozen=True)
class Transfer:
    """What transfer found: ``T_cam_from_target`` (4, 4) the scene's target frame; the test tool's and the
    target's points (M, 3), (P, 3) in it; ``keypoints`` q_func, q_grasp, q_center with confidence and source;
    ``backend_answers`` (step, backend, request, answer) of any backend that gave one; ``tool_mask`` (H, W)
    bool the refined tool mask the points came from and ``mask_added_px`` the pixels it added to the scene's."""

    function: str
    T_cam_from_target: np.ndarray
    tool_points: np.ndarray
    target_points: np.ndarray
    keypoints: dict[str, Keypoint]
    backend_answers: list[tuple[str, str, dict, object]]
    tool_mask: np.ndarray
    mask_added_px: int


def _check(demo: DemoTool, scene: Scene) -> None:
    if demo.function not in FUNCTIONS:
        raise InputError(f"the demo's function {demo.function!r} is not one of {', '.join(FUNCTIONS)}")
    if scene.functions and demo.function not in scene.functions:
        raise InputError(
            f"the demo performs {demo.function} but the scene's task asks for {', '.join(scene.functions)}"
        )
    missing = [r for r in ("tool", "target") if r not in scene.masks]
    if missing:
        raise InputError(f"the scene has no {missing[0]} mask; transfer needs the tool and target masks")


def tool_mask(scene: Scene) -> np.ndarray:
    """The scene's tool mask (H, W) bool with the thin parts the detector's mask lost
    (:func:`mftool.perception.refine_mask.refine_mask`, kept out of the target's mask), on the support plane
    fitted without the two objects."""
    tool, target = (np.asarray(scene.masks[r], bool) for r in ("tool", "target"))
    plane = fit_support_plane(scene.K, scene.depth_m, exclude=tool | target)
    return refine_mask(scene.rgb, scene.depth_m, scene.K, plane, tool, target)


def _answer(answers: list, step: str, backend: str, request: dict, instance: object) -> None:
    answer = getattr(instance, "answer", None)
    if answer is not None:
        answers.append((step, backend, request, answer))


def transfer(demo: DemoTool, scene: Scene, config: TransferConfig | None = None) -> Transfer:
    """Run algorithm 1: K_R^0 on the scene's tool for the demo's K_H^0. The test tool's points are completed
    where the depth lost them (a thin handle, a steel blade: :mod:`mftool.perception.footprint`), so its
    shape, and the points the plan grasps, hold the parts its mask shows. (The demo's are not: completed,
    with the hand and its own mask at frame 0, the demo tools' shapes matched worse on the bench.)"""
    config = config or TransferConfig()
    _check(demo, scene)
    mask = tool_mask(scene)
    clouds = scene_clouds(scene.K, scene.depth_m, mask, scene.masks["target"])
    tool_points = completed(
        scene.K, clouds.T_cam_from_target, mask, scene.depth_m, clouds.tool_points, clouds.floor_m
    )
    view = ToolView(
        points=tool_points,
        K=pinhole.camera(scene.K),
        T_cam_from_target=clouds.T_cam_from_target,
        rgb=scene.rgb,
        depth_m=scene.depth_m,
        mask=mask,
    )
    proposer = None if config.region == NO_REGION else backends.create("region", config.region)
    matcher = backends.create("keypoint_transfer", config.correspondence)
    answers: list[tuple[str, str, dict, object]] = []
    found: dict[str, Keypoint] = {}
    for k in TRANSFERRED:
        p = demo.keypoints[f"p_{k}"]
        request = {"keypoint": k, "function": demo.function, "demo_pixel": demo.view.pixels(p).tolist()}
        region = None
        if proposer is not None:
            region = np.asarray(
                proposer(keypoint=k, function=demo.function, demo=demo.view, scene=view), bool
            )
            if region.shape != view.mask.shape:
                raise InputError(
                    f"region backend {config.region!r} answered a {region.shape} mask for a "
                    f"{view.mask.shape} image"
                )
            _answer(answers, "region", config.region, request, proposer)
        found[f"q_{k}"] = matcher(
            keypoint=k,
            demo_keypoints={f"p_{j}": demo.keypoints[f"p_{j}"] for j in TRANSFERRED},
            demo=demo.view,
            scene=view,
            region=region,
        )
        _answer(answers, "keypoint_transfer", config.correspondence, request, matcher)
    apart = float(np.linalg.norm(found["q_func"].p - found["q_grasp"].p))
    if apart < MIN_APART_M:
        raise InputError(
            f"keypoint transfer ({config.correspondence!r}) put q_func and q_grasp {100 * apart:.1f} cm apart "
            f"on the scene's tool (need {100 * MIN_APART_M:.0f} cm for a function frame); try another "
            "--correspondence"
        )
    found["q_center"] = center_point(tool_points, up=np.array([0.0, 0.0, 1.0]), floor_m=clouds.floor_m)
    return Transfer(
        function=demo.function,
        T_cam_from_target=clouds.T_cam_from_target,
        tool_points=tool_points,
        target_points=clouds.target_points,
        keypoints=found,
        backend_answers=answers,
        tool_mask=mask,
        mask_added_px=int(np.count_nonzero(mask & ~np.asarray(scene.masks["tool"], bool))),
    )

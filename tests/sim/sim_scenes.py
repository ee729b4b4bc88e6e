"""Robot scenes written as plain SimScene messages, for the physics and oracle tests."""

import numpy as np

from mftool.geometry import se3, so3
from mftool.log._generated.sim_scene_pb2 import SimScene
from mftool.log.convert import pose
from mftool.sim import assets

PAIRS = {
    "pour": ("mug", "bowl"),
    "cut": ("knife", "cutting_board"),
    "scoop": ("spoon", "tub"),
    "brush": ("brush", "plate"),
    "pound": ("hammer", "nail_block"),
}


def make_scene(function: str, yaw: float = 0.3, tool: str | None = None) -> SimScene:
    """A robot scene: the tool (default: the function's demo tool in PAIRS) resting at (0.50, -0.12), the
    target at (0.55, 0.10), in base."""
    scene = SimScene(frame_id="base", function=function, layout_seed=0, kind="scene")
    names = (tool or PAIRS[function][0], PAIRS[function][1])
    for name, role, xy, a in zip(
        names, ("tool", "target"), ((0.5, -0.12), (0.55, 0.1)), (yaw, 0.0), strict=True
    ):
        model = assets.build(name, 0)
        T = se3.make(so3.exp(np.array([0.0, 0.0, a])), np.array([*xy, 0.0])) @ model.T_rest
        scene.objects.add(name=name, shape_seed=0, role=role).pose.CopyFrom(pose(T))
    return scene

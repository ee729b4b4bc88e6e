"""Stage 3, function frame-based action generation (paper section 3.4, appendix C): ``optimise`` holds the
trajectory optimiser (:func:`optimise`; the problem in ``problem``, its reference in ``reference``, its
infeasibility checks in ``feasibility``), ``warp`` the demo's warping, ``grasp`` the grasp sampler, ``stage``
the typed function (:func:`plan`) and ``log`` its channel adapter (:func:`run_plan`, ``mftool plan``)."""

from mftool.stages.plan.collision import Box
from mftool.stages.plan.grasp import Grasp, GraspConfig, sample_grasps
from mftool.stages.plan.log import PlanSummary, read_inputs, run_plan
from mftool.stages.plan.optimise import optimise
from mftool.stages.plan.problem import (
    Limits,
    OptimiserConfig,
    PlanInfeasible,
    ToolTrajectory,
    TrajectoryProblem,
)
from mftool.stages.plan.stage import Plan, PlanConfig, PlanInputs, plan
from mftool.stages.plan.warp import WarpConfig, warp

__all__ = [
    "Box",
    "Grasp",
    "GraspConfig",
    "Limits",
    "OptimiserConfig",
    "Plan",
    "PlanConfig",
    "PlanInfeasible",
    "PlanInputs",
    "PlanSummary",
    "ToolTrajectory",
    "TrajectoryProblem",
    "WarpConfig",
    "optimise",
    "plan",
    "read_inputs",
    "run_plan",
    "sample_grasps",
    "warp",
]

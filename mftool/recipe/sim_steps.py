"""The simulator's commands as recipe steps: ``check`` (`mftool sim check`) and ``oracle`` (`mftool sim
oracle`, the scripted expert's plan, a positive control for ``check``). Both apply to simulated scenes only."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mftool.errors import ConfigError
from mftool.recipe.stages import NotApplicable
from mftool.sim import checks, oracle, scenelog
from mftool.sim.physics import PhysicsConfig


@dataclass(frozen=True)
class CheckSummary:
    """What ``check`` found: the scene's function, tool and target, the verdict and its reason, the metrics
    by name ({"value", "unit"})."""

    output: str
    function: str
    tool: str
    target: str
    success: bool
    reason: str
    metrics: dict[str, dict[str, Any]]


def run_check(
    scene: os.PathLike[str], plan: os.PathLike[str], output: os.PathLike[str], config: PhysicsConfig
) -> CheckSummary:
    """`mftool sim check SCENE PLAN -o OUTPUT`; not applicable to a scene the simulator did not make (there is
    no layout to rebuild)."""
    if not scenelog.is_sim_scene(scene):
        raise NotApplicable(f"{Path(scene).name} is not a simulated scene; sim check applies to those only")
    lo, hi = checks.DT_RANGE_S
    if not lo <= config.dt_s <= hi:
        raise ConfigError(f"check.dt_s {config.dt_s}: expected a time step in [{lo:g}, {hi:g}] seconds")
    report = checks.report_dict(checks.check_logs(scene, plan, out_path=output, config=config))
    return CheckSummary(
        output=str(output),
        function=report["function"],
        tool=report["tool"],
        target=report["target"],
        success=report["success"],
        reason=report["reason"],
        metrics=report["metrics"],
    )


@dataclass(frozen=True)
class OracleConfig:
    """The expert plan's options: ``fps``, the rate of its end-effector poses (Hz)."""

    fps: float = oracle.PLAN_FPS

    def __post_init__(self) -> None:
        if not self.fps > 0:
            raise ValueError(f"fps {self.fps}: expected a positive rate (Hz)")


@dataclass(frozen=True)
class OracleSummary:
    """The expert plan written: its end-effector poses and their time span."""

    output: str
    poses: int
    duration_s: float


def run_oracle(scene: os.PathLike[str], output: os.PathLike[str], config: OracleConfig) -> OracleSummary:
    """`mftool sim oracle SCENE -o OUTPUT`: the scripted expert's plan from the scene's ground truth."""
    if not scenelog.is_sim_scene(scene):
        raise NotApplicable(f"{Path(scene).name} is not a simulated scene; the expert plans from its truth")
    plan = oracle.write_oracle(scene, output, fps=config.fps)
    return OracleSummary(str(output), len(plan.t_s), float(plan.t_s[-1] - plan.t_s[0]))

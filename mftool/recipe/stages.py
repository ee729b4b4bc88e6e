"""The steps a recipe can name: each a stage's log adapter, its config dataclass and the inputs it reads.

A step's adapter is called as ``run(*input_paths, output_path, config)`` (``run(*input_paths, output_path)``
for a stage without parameters; plus ``function=`` where the stage takes the recipe's function) and returns a summary dataclass, whose fields the runner records and prints.
Adapters and configs are named ``"module:attribute"`` and imported when a recipe uses them, so listing the
stages costs nothing and a stage that is not in this build is a one-line error, not an import failure.

To add a stage: one :class:`Stage` in :data:`STAGES` (or :func:`register` from a plug-in), e.g.
``Stage("transfer", ("extract", "scene"), "mftool.stages.transfer:run_transfer",
"mftool.stages.transfer:TransferConfig")``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mftool.errors import ConfigError

#: The run's own inputs (``mftool run --demo D --scene S``); every other input is an earlier step's output.
RUN_INPUTS = ("demo", "scene")


class NotApplicable(Exception):
    """Raised by an adapter whose step does not apply to these inputs (``check`` on a scene that was not
    simulated); the runner reports the step as not run, with this message, and goes on."""


def plain_figures(summary: dict[str, Any]) -> str:
    """A summary's scalar fields (not its output path) as ``name value``, comma separated."""
    return ", ".join(
        f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
        for k, v in summary.items()
        if k != "output" and isinstance(v, str | int | float | bool)
    )


@dataclass(frozen=True)
class Stage:
    """A step a recipe can name.

    ``inputs``: the roles its adapter reads, in call order; each is a run input (:data:`RUN_INPUTS`) or the
    name of an earlier step, unless the recipe maps it to another (``inputs: {plan: oracle}``).
    ``run``, ``config``: the adapter and its config dataclass, or ``"module:attribute"`` names of them;
    ``config`` None for a stage without parameters.
    ``figures``: the key figures of a summary (as a dict) for the run's table.
    ``takes_function``: whether the adapter is given the recipe's function (``function=``).
    ``about``: what it does, in a few words (`mftool run --help`).
    """

    name: str
    inputs: tuple[str, ...]
    run: Callable[..., Any] | str
    config: type | str | None
    figures: Callable[[dict[str, Any]], str] = plain_figures
    takes_function: bool = False
    about: str = ""

    def resolve_run(self) -> Callable[..., Any]:
        return _resolve(self.run, self.name)

    def resolve_config(self) -> type | None:
        return None if self.config is None else _resolve(self.config, self.name)


def _import(ref: Any) -> Any | None:
    """The object a ``"module:attribute"`` names (or ``ref`` itself when it is one), None when the module is
    not in this build. A module that is there but fails to import raises, as a bug does."""
    if not isinstance(ref, str):
        return ref
    module, _, attr = ref.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except ModuleNotFoundError as exc:
        if exc.name and module.startswith(exc.name):
            return None
        raise


def _resolve(ref: Any, stage: str) -> Any:
    found = _import(ref)
    if found is None:
        raise ConfigError(
            f"stage {stage!r}: {ref.partition(':')[0]} is not in this build; available stages: "
            + ", ".join(available())
        )
    return found


def available() -> list[str]:
    """The registered stages whose adapters this build has."""
    return [name for name, stage in STAGES.items() if _import(stage.run) is not None]


def register(stage: Stage) -> None:
    """Add ``stage`` to :data:`STAGES` (a name already registered is an error)."""
    if stage.name in STAGES:
        raise ConfigError(f"stage {stage.name!r} is already registered")
    STAGES[stage.name] = stage


def _gt_extract_figures(s: dict[str, Any]) -> str:
    keyframes = "; ".join(f"{p['function']} t_g {p['t_g']} t_f {p['t_f']}" for p in s["steps"])
    return f"{s['frames']} frames of ground truth; {keyframes}"


def _extract_figures(s: dict[str, Any]) -> str:
    keyframes = "; ".join(f"{p['function']} t_g {p['t_g']} t_f {p['t_f']}" for p in s["steps"])
    return f"{s['frames']} frames ({s['tracked']} tracked, {s['bridged']} bridged); {keyframes}"


def _check_figures(s: dict[str, Any]) -> str:
    return f"{'success' if s['success'] else 'failure'}: {s['reason']}"


def _oracle_figures(s: dict[str, Any]) -> str:
    return f"{s['poses']} end-effector poses over {s['duration_s']:.2f} s"


STAGES: dict[str, Stage] = {
    s.name: s
    for s in (
        Stage(
            "extract",
            ("demo",),
            "mftool.stages.extract:run_extract",
            "mftool.stages.extract:ExtractConfig",
            _extract_figures,
            takes_function=True,
            about="stage 1: function plan, keypoints and function frames from the demo",
        ),
        Stage(
            "gt_extract",
            ("demo",),
            "mftool.eval.gt_extract:write_gt_extract",
            None,
            _gt_extract_figures,
            about="extract's log from a simulated demo's ground truth (an upper bound)",
        ),
        Stage(
            "transfer",
            ("extract", "scene"),
            "mftool.stages.transfer:run_transfer",
            "mftool.stages.transfer:TransferConfig",
            about="K_R^0 on the scene's tool",
        ),
        Stage(
            "align",
            ("transfer",),
            "mftool.stages.align:run_align",
            "mftool.stages.align:AlignConfig",
            about="Pi_R^0 and the function keyframe",
        ),
        Stage(
            "plan",
            ("align",),
            "mftool.stages.plan:run_plan",
            "mftool.stages.plan:PlanConfig",
            about="the tool and end-effector trajectories and the grasp",
        ),
        Stage(
            "oracle",
            ("scene",),
            "mftool.recipe.sim_steps:run_oracle",
            "mftool.recipe.sim_steps:OracleConfig",
            _oracle_figures,
            about="the simulator's expert plan from ground truth (a positive control)",
        ),
        Stage(
            "check",
            ("scene", "plan"),
            "mftool.recipe.sim_steps:run_check",
            "mftool.sim.physics:PhysicsConfig",
            _check_figures,
            about="execute the plan in MuJoCo and judge the function (simulated scenes)",
        ),
    )
}

"""Recipes (floor 4): YAML files composing the stages with their parameters (``spec``), the registry of steps
they can name (``stages``), configs typed by each stage's dataclass (``config``), and the runner that chains
them with a cache keyed by input hashes and parameters (``runner``, `mftool run`). Format: docs/recipes.md."""

from mftool.recipe.config import Override, build_config, parse_override
from mftool.recipe.runner import NOT_RUN, RAN, SKIPPED, RunResult, StepResult, bind, result_dict, run_recipe
from mftool.recipe.spec import Recipe, Step, find_recipe, load_recipe, recipe_names
from mftool.recipe.stages import RUN_INPUTS, STAGES, NotApplicable, Stage, available, register

__all__ = [
    "NOT_RUN",
    "RAN",
    "RUN_INPUTS",
    "SKIPPED",
    "STAGES",
    "NotApplicable",
    "Override",
    "Recipe",
    "RunResult",
    "Stage",
    "Step",
    "StepResult",
    "available",
    "bind",
    "build_config",
    "find_recipe",
    "load_recipe",
    "parse_override",
    "recipe_names",
    "register",
    "result_dict",
    "run_recipe",
]

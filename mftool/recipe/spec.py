"""Recipes: YAML files that compose the stages, with their parameters, into the steps `mftool run` runs.

A recipe (``recipes/pour.yaml``; format in docs/recipes.md)::

    function: pour
    description: MimicFunc on a pour demo and a robot scene
    steps:
      - stage: extract
        params: {hand_backend: mediapipe}
      - stage: check
        inputs: {plan: oracle}   # a role read from another step than the one of its name
        params: {dt_s: 0.002}

:func:`load_recipe` checks its structure against the stage registry (stages, inputs, parameter mappings)
before any data is read; each step's parameters are checked against its config dataclass when it is bound.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

import mftool
from mftool.errors import ConfigError
from mftool.functions import FUNCTIONS, canonical_function
from mftool.recipe.stages import RUN_INPUTS, STAGES, Stage

#: Where a bare recipe name (``mftool run pour``) is looked up: a clone's (or editable install's) recipes/,
#: then the copy a wheel installs under the environment's share/.
RECIPE_DIRS = (
    Path(mftool.__file__).resolve().parent.parent / "recipes",
    Path(sys.prefix) / "share" / "mftool" / "recipes",
)
RECIPE_KEYS = ("function", "description", "steps")
STEP_KEYS = ("stage", "params", "inputs")


@dataclass(frozen=True)
class Step:
    """One step: its ``stage`` (also the step's name and output file, ``OUTDIR/<stage>.mcap``), its
    parameters (a nested mapping) and where each of the stage's input roles comes from (a run input or an
    earlier step)."""

    stage: str
    params: dict[str, Any] = field(default_factory=dict)
    inputs: dict[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.stage

    @property
    def entry(self) -> Stage:
        return STAGES[self.stage]


@dataclass(frozen=True)
class Recipe:
    """A loaded recipe: its ``name`` (the file's stem), file, function, description and steps in order."""

    name: str
    path: Path
    function: str
    description: str
    steps: tuple[Step, ...]

    def step(self, name: str) -> Step:
        for s in self.steps:
            if s.name == name:
                return s
        raise ConfigError(f"{self.path}: no step {name!r}; steps: {', '.join(s.name for s in self.steps)}")

    def needs(self) -> list[str]:
        """The run inputs (:data:`RUN_INPUTS`) some step reads."""
        used = {src for s in self.steps for src in s.inputs.values()}
        return [r for r in RUN_INPUTS if r in used]


def recipe_names() -> list[str]:
    """The recipes a bare name finds, sorted."""
    found = {p.stem for d in RECIPE_DIRS if d.is_dir() for p in d.glob("*.yaml")}
    return sorted(found)


def find_recipe(ref: str | os.PathLike[str]) -> Path:
    """The recipe file ``ref`` names: a path to a file, else a bare name looked up in :data:`RECIPE_DIRS`."""
    path = Path(ref)
    if path.is_file():
        return path
    if path.name == str(ref) and not path.suffix:
        for d in RECIPE_DIRS:
            if (d / f"{ref}.yaml").is_file():
                return d / f"{ref}.yaml"
    raise ConfigError(
        f"{ref}: no such recipe file; or a bare name: {', '.join(recipe_names()) or 'none found'}"
    )


def load_recipe(ref: str | os.PathLike[str]) -> Recipe:
    """Read and check the recipe ``ref`` (a path or a bare name, see :func:`find_recipe`)."""
    path = find_recipe(ref)
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1})" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{at}: {getattr(exc, 'problem', exc)}") from None
    return parse_recipe(doc, path)


def parse_recipe(doc: Any, path: Path) -> Recipe:
    """A :class:`Recipe` from the YAML document ``doc`` read from ``path``."""
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{path}: expected a mapping with {', '.join(RECIPE_KEYS)}")
    _known_keys(doc, RECIPE_KEYS, str(path))
    function = canonical_function(str(doc.get("function", "")))
    if function is None:
        raise ConfigError(f"{path}: function {doc.get('function')!r}: expected one of {', '.join(FUNCTIONS)}")
    raw_steps = doc.get("steps")
    if not isinstance(raw_steps, list) or not raw_steps:
        raise ConfigError(f"{path}: steps: expected a list of steps, each with a stage")
    steps: list[Step] = []
    for i, raw in enumerate(raw_steps):
        steps.append(_step(raw, f"{path}: steps[{i}]", [s.name for s in steps]))
    return Recipe(path.stem, path, function, str(doc.get("description", "")), tuple(steps))


def _known_keys(doc: Mapping, keys: tuple[str, ...], where: str) -> None:
    unknown = [k for k in doc if k not in keys]
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; keys: {', '.join(keys)}")


def _step(raw: Any, where: str, earlier: list[str]) -> Step:
    if isinstance(raw, str):
        raw = {"stage": raw}
    if not isinstance(raw, Mapping) or "stage" not in raw:
        raise ConfigError(f"{where}: expected a mapping with a stage ({', '.join(STAGES)})")
    _known_keys(raw, STEP_KEYS, where)
    stage = raw["stage"]
    if stage not in STAGES:
        raise ConfigError(f"{where}: unknown stage {stage!r}; stages: {', '.join(STAGES)}")
    where = f"{where} ({stage})"
    if stage in earlier:
        raise ConfigError(f"{where}: a second {stage} step; each stage runs once in a recipe")
    params = raw.get("params") or {}
    mapped = raw.get("inputs") or {}
    for what, value in (("params", params), ("inputs", mapped)):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: {what}: expected a mapping, got {value!r}")
    roles = STAGES[stage].inputs
    inputs = {}
    for role in roles:
        source = str(mapped.get(role, role))
        if source not in RUN_INPUTS and source not in earlier:
            raise ConfigError(
                f"{where}: input {role!r} would come from {source!r}, which is neither a run input "
                f"({', '.join(RUN_INPUTS)}) nor an earlier step ({', '.join(earlier) or 'none'})"
            )
        inputs[role] = source
    extra = [r for r in mapped if r not in roles]
    if extra:
        raise ConfigError(f"{where}: inputs: {stage} reads no {extra[0]!r}; it reads {', '.join(roles)}")
    return Step(stage, dict(params), inputs)

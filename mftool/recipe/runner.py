"""`mftool run`: a recipe's steps in order, each writing ``OUTDIR/<step>.mcap``, skipping a step whose inputs
and parameters are those of its last run.

Each step that ran leaves ``OUTDIR/<step>.json``: the stage, mftool's version, the resolved parameters, the
sha256 of each input log and of the output, the seconds it took and the stage's summary. A step is skipped
when that record matches (same version, parameters and input hashes) and the output is still the file it
wrote. Outputs are deterministic, so a step whose rerun writes the same bytes leaves the steps after it
skipped too.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mftool
from mftool.errors import ConfigError, InputError, MftoolError
from mftool.log.reader import file_sha256
from mftool.recipe.config import Override, as_params, build_config, parse_override, with_override
from mftool.recipe.spec import Recipe, Step
from mftool.recipe.stages import RUN_INPUTS, NotApplicable

RAN, SKIPPED, NOT_RUN = "ran", "skipped", "not run"


class StepError(MftoolError):
    """A step failed on its inputs: the stage's own one-line error, prefixed with the step."""

    def __init__(self, step: str, exc: MftoolError) -> None:
        super().__init__(f"step {step}: {exc}")
        self.exit_code = exc.exit_code


@dataclass(frozen=True)
class StepResult:
    """One step of a run: ``status`` ran, skipped (unchanged since its record) or not run (with ``note``);
    ``summary`` the stage's summary as a dict; ``figures`` its key figures in words."""

    step: str
    stage: str
    status: str
    seconds: float
    output: str | None
    summary: dict[str, Any] = field(default_factory=dict)
    figures: str = ""
    note: str = ""


@dataclass(frozen=True)
class RunResult:
    """A whole run: the recipe, its function, the output folder and the steps in order."""

    recipe: str
    function: str
    out_dir: str
    steps: list[StepResult]


@dataclass(frozen=True)
class BoundStep:
    """A step with its config built and its inputs resolved to files."""

    step: Step
    config: Any
    inputs: dict[str, Path]
    output: Path

    @property
    def params(self) -> dict[str, Any]:
        return {} if self.config is None else as_params(self.config)


def step_config(recipe: Recipe, step: Step, overrides: Sequence[Override] = ()) -> Any:
    """The config dataclass of ``step``: the recipe's parameters, then ``overrides`` for this step (None for a
    stage without parameters)."""
    params: Mapping[str, Any] = step.params
    for o in overrides:
        if o.step == step.name:
            params = with_override(params, o)
    where, cls = f"{recipe.path}: {step.name}", step.entry.resolve_config()
    if cls is None:
        if params:
            o = next((o for o in overrides if o.step == step.name), None)
            raise ConfigError(f"{o.where if o else where}: the {step.stage} stage takes no parameters")
        return None
    return build_config(cls, params, where)


def bind(
    recipe: Recipe, run_inputs: Mapping[str, Path | None], out_dir: Path, overrides: Sequence[str] = ()
) -> list[BoundStep]:
    """Every step's config and files, checked before anything runs: an override for a step the recipe lacks,
    a parameter its config has not, or a run input it needs and was not given is a one-line error."""
    parsed = [parse_override(o) for o in overrides]
    names = [s.name for s in recipe.steps]
    for o in parsed:
        if o.step not in names:
            raise ConfigError(f"{o.where}: {recipe.path} has no step {o.step!r}; steps: {', '.join(names)}")
    for name in recipe.needs():
        path = run_inputs.get(name)
        if path is None:
            users = [s.name for s in recipe.steps if name in s.inputs.values()]
            raise InputError(f"{recipe.path}: step {users[0]} reads the {name} log; pass --{name} FILE.mcap")
        if not Path(path).is_file():
            raise InputError(f"--{name} {path}: no such file")
    out = []
    for step in recipe.steps:
        files = {
            role: Path(run_inputs[src]) if src in RUN_INPUTS else out_dir / f"{src}.mcap"
            for role, src in step.inputs.items()
        }
        out.append(BoundStep(step, step_config(recipe, step, parsed), files, out_dir / f"{step.name}.mcap"))
    return out


def run_recipe(
    recipe: Recipe,
    run_inputs: Mapping[str, Path | None],
    out_dir: str | os.PathLike[str],
    *,
    overrides: Sequence[str] = (),
    force: bool = False,
    on_step: Callable[[str], None] = lambda name: None,
) -> RunResult:
    """Run ``recipe``'s steps in order on ``run_inputs`` (``{"demo": ..., "scene": ...}``) into ``out_dir``
    (made if missing). ``force`` reruns every step; ``on_step`` is told each step's name as it starts."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"-o {out_dir}: is a file; give a folder for the steps' logs")
    bound = bind(recipe, run_inputs, out_dir, overrides)
    out_dir.mkdir(parents=True, exist_ok=True)
    results: list[StepResult] = []
    missing: dict[str, str] = {}  # step -> why its output does not exist
    for b in bound:
        on_step(b.step.name)
        absent = [src for src in b.step.inputs.values() if src in missing]
        if absent:
            note = f"needs {absent[0]}, which did not run"
            missing[b.step.name] = note
            results.append(StepResult(b.step.name, b.step.stage, NOT_RUN, 0.0, None, note=note))
            continue
        result = _run_step(b, recipe.function, force)
        if result.status == NOT_RUN:
            missing[b.step.name] = result.note
        results.append(result)
    return RunResult(recipe.name, recipe.function, str(out_dir), results)


def _key(b: BoundStep, function: str) -> dict[str, Any]:
    """What a step's result depends on: stage, version, parameters, and the content of each input."""
    params = b.params
    if b.step.entry.takes_function:
        params = {**params, "function": function}
    return {
        "stage": b.step.stage,
        "mftool_version": mftool.__version__,
        "params": params,
        "inputs": {role: file_sha256(path) for role, path in b.inputs.items()},
    }


def _record_path(b: BoundStep) -> Path:
    return b.output.with_suffix(".json")


def _cached(b: BoundStep, key: dict[str, Any]) -> dict[str, Any] | None:
    """The step's record when it matches ``key`` and its output is the file it wrote, else None."""
    path = _record_path(b)
    if not path.is_file() or not b.output.is_file():
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    same = all(record.get(k) == v for k, v in key.items())
    return record if same and record.get("output_sha256") == file_sha256(b.output) else None


def _run_step(b: BoundStep, function: str, force: bool) -> StepResult:
    entry = b.step.entry
    key = _key(b, function)
    record = None if force else _cached(b, key)
    if record is not None:
        summary = record["summary"]
        return StepResult(
            b.step.name, b.step.stage, SKIPPED, 0.0, str(b.output), summary, entry.figures(summary)
        )
    run = entry.resolve_run()
    kwargs = {"function": function} if entry.takes_function else {}
    config = () if b.config is None else (b.config,)
    t0 = time.perf_counter()
    try:
        summary_obj = run(*b.inputs.values(), b.output, *config, **kwargs)
    except NotApplicable as exc:
        return StepResult(b.step.name, b.step.stage, NOT_RUN, 0.0, None, note=str(exc))
    except MftoolError as exc:
        raise StepError(b.step.name, exc) from None
    seconds = time.perf_counter() - t0
    summary = _jsonable(summary_obj)
    record = {**key, "output_sha256": file_sha256(b.output), "seconds": round(seconds, 3), "summary": summary}
    _write_json(_record_path(b), record)
    return StepResult(b.step.name, b.step.stage, RAN, seconds, str(b.output), summary, entry.figures(summary))


def _jsonable(summary: Any) -> dict[str, Any]:
    """A summary dataclass as a JSON round-tripped dict (numpy numbers as numbers, tuples as lists)."""
    plain = dataclasses.asdict(summary) if dataclasses.is_dataclass(summary) else dict(summary or {})
    return json.loads(json.dumps(plain, default=_number))


def _number(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)


def _write_json(path: Path, doc: dict[str, Any]) -> None:
    """Write ``doc`` to ``path`` (a record cut short by a crash does not parse, so its step simply reruns)."""
    path.write_text(json.dumps(doc, indent=2) + "\n")  # in field order, as the summary prints


def result_dict(result: RunResult) -> dict[str, Any]:
    """A run as plain data (for --json)."""
    return dataclasses.asdict(result)

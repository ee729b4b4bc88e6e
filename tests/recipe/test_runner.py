"""`mftool run`: steps in order, skipped when their inputs' hashes and parameters are unchanged, typed
overrides, one-line errors, and the summary. A tiny test-only stage (copying /task with a suffix) stands in
for the slow ones; extract and check run for real in their own tests."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from mftool.cli.main import main
from mftool.errors import ConfigError, InputError
from mftool.log import convert
from mftool.log._generated.task_pb2 import Task
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter
from mftool.recipe import NOT_RUN, RAN, SKIPPED, STAGES, Stage, load_recipe, run_recipe
from mftool.recipe.config import build_config, parse_override, with_override

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_logs"
CALLS: list[str] = []


@dataclass(frozen=True)
class TagConfig:
    """The test stage's options, one of each type the overrides read."""

    suffix: str = ""
    repeat: int = 1
    scale: float = 1.0
    loud: bool = False
    note: str | None = None
    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.repeat < 1:
            raise ValueError(f"repeat {self.repeat}: expected at least 1")


@dataclass(frozen=True)
class TagSummary:
    output: str
    text: str
    scale: float


def run_tag(source: Path, output: Path, config: TagConfig) -> TagSummary:
    """Copy the /task of ``source`` to ``output`` with ``config.suffix`` appended ``repeat`` times."""
    CALLS.append(output.stem)
    with LogReader(source) as r:
        task = r.read("/task")[0].proto
    text = task.text + config.suffix * config.repeat
    with LogWriter(output) as w:
        w.write("/task", Task(timestamp=convert.stamp(0), text=text), 0)
    return TagSummary(str(output), text, config.scale)


@pytest.fixture(autouse=True)
def tag_stages(monkeypatch: pytest.MonkeyPatch) -> None:
    CALLS.clear()
    monkeypatch.setitem(STAGES, "first", Stage("first", ("demo",), run_tag, TagConfig))
    monkeypatch.setitem(STAGES, "second", Stage("second", ("first",), run_tag, TagConfig))


def _recipe(tmp_path: Path, doc: dict, name: str = "tags") -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.fixture
def demo(tmp_path: Path) -> Path:
    """A tiny demo: a log with /task alone."""
    path = tmp_path / "demo.mcap"
    with LogWriter(path) as w:
        w.write("/task", Task(timestamp=convert.stamp(0), text="pour"), 0)
    return path


@pytest.fixture
def tags(tmp_path: Path) -> Path:
    doc = {"function": "pour", "steps": [{"stage": "first", "params": {"suffix": "!"}}, {"stage": "second"}]}
    return _recipe(tmp_path, doc)


def _statuses(result) -> list[str]:
    return [s.status for s in result.steps]


def test_run_skips_a_step_whose_inputs_and_params_are_unchanged(tmp_path: Path, demo: Path, tags: Path):
    recipe, out = load_recipe(tags), tmp_path / "out"
    first = run_recipe(recipe, {"demo": demo}, out)
    assert _statuses(first) == [RAN, RAN] and CALLS == ["first", "second"]
    assert first.steps[1].summary["text"] == "pour!"
    record = json.loads((out / "first.json").read_text())
    assert record["inputs"] == {"demo": file_sha256(demo)}
    assert record["params"]["suffix"] == "!" and record["output_sha256"] == file_sha256(out / "first.mcap")

    again = run_recipe(recipe, {"demo": demo}, out)
    assert _statuses(again) == [SKIPPED, SKIPPED] and CALLS == ["first", "second"]
    assert again.steps[1].summary == first.steps[1].summary  # from the record, figures and all
    assert again.steps[1].figures == first.steps[1].figures


def test_run_reruns_what_changed_and_only_that(tmp_path: Path, demo: Path, tags: Path):
    recipe, out = load_recipe(tags), tmp_path / "out"
    run_recipe(recipe, {"demo": demo}, out)
    CALLS.clear()
    # A parameter of the last step: only it reruns.
    assert _statuses(run_recipe(recipe, {"demo": demo}, out, overrides=["second.suffix=?"])) == [SKIPPED, RAN]
    # A parameter that leaves the first step's output byte-identical: the second reads the same input.
    result = run_recipe(recipe, {"demo": demo}, out, overrides=["first.scale=2", "second.suffix=?"])
    assert _statuses(result) == [RAN, SKIPPED]
    # One that changes it: both rerun.
    result = run_recipe(recipe, {"demo": demo}, out, overrides=["first.suffix=!!", "second.suffix=?"])
    assert _statuses(result) == [RAN, RAN] and result.steps[1].summary["text"] == "pour!!?"
    # New demo content (same path): both rerun.
    with LogWriter(demo) as w:
        w.write("/task", Task(timestamp=convert.stamp(0), text="scoop"), 0)
    assert _statuses(run_recipe(recipe, {"demo": demo}, out)) == [RAN, RAN]
    # An output deleted or edited since: its step reruns.
    (out / "second.mcap").unlink()
    assert _statuses(run_recipe(recipe, {"demo": demo}, out)) == [SKIPPED, RAN]
    shutil.copy(demo, out / "first.mcap")
    assert _statuses(run_recipe(recipe, {"demo": demo}, out)) == [RAN, SKIPPED]
    assert _statuses(run_recipe(recipe, {"demo": demo}, out, force=True)) == [RAN, RAN]


def test_overrides_are_typed_by_the_config_fields(tmp_path: Path, demo: Path, tags: Path):
    recipe, out = load_recipe(tags), tmp_path / "out"
    overrides = [
        "first.repeat=3",
        "first.scale=0.5",
        "first.loud=true",
        "first.offset=[1, 2.5]",
        "second.suffix=7",
        "second.note=none",
    ]
    result = run_recipe(recipe, {"demo": demo}, out, overrides=overrides)
    params = json.loads((out / "first.json").read_text())["params"]
    assert params == {
        "suffix": "!",
        "repeat": 3,
        "scale": 0.5,
        "loud": True,
        "note": None,
        "offset": [1.0, 2.5],
    }
    second = json.loads((out / "second.json").read_text())["params"]
    assert second["suffix"] == "7" and second["note"] is None  # text stays text
    assert result.steps[1].summary["text"] == "pour!!!7"
    assert result.steps[0].figures == "text pour!!!, scale 0.5"


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("nope.suffix=x", "-p nope.suffix: .* has no step 'nope'; steps: first, second"),
        (
            "first.colour=red",
            "-p first.colour: TagConfig has no parameter 'colour'; parameters: suffix, repeat",
        ),
        ("first.repeat=many", "-p first.repeat: expected an integer, got 'many'"),
        ("first.repeat=1.5", "-p first.repeat: expected an integer, got 1.5"),
        ("first.loud=maybe", "-p first.loud: expected true or false"),
        ("first.scale=fast", "-p first.scale: expected a number"),
        ("first.offset=[1]", "-p first.offset: expected 2 values, got 1"),
        ("first.repeat=0", "first: repeat 0: expected at least 1"),
        ("first", "-p first: expected STEP.PARAM=VALUE"),
    ],
)
def test_a_bad_override_is_a_one_line_error(tmp_path: Path, demo: Path, tags: Path, override: str, message):
    with pytest.raises(ConfigError, match=message) as err:
        run_recipe(load_recipe(tags), {"demo": demo}, tmp_path / "out", overrides=[override])
    assert "\n" not in str(err.value)
    assert CALLS == []  # checked before anything runs


def test_nested_config_overrides_reach_into_the_nested_dataclass():
    from mftool.stages.extract import ExtractConfig

    params = with_override({"track": {"lk_levels": 2}}, parse_override("extract.track.icp_iterations=40"))
    config = build_config(ExtractConfig, params, "recipe: extract")
    assert config.track.icp_iterations == 40 and config.track.lk_levels == 2
    with pytest.raises(ConfigError, match=r"-p extract.track.nope: TrackConfig has no parameter 'nope'"):
        build_config(ExtractConfig, with_override({}, parse_override("extract.track.nope=1")), "r")
    with pytest.raises(ConfigError, match=r"r: track: takes TrackConfig parameters"):
        build_config(ExtractConfig, {"track": 3}, "r")


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        (
            {"function": "pour", "steps": [{"stage": "fold"}]},
            r"steps\[0\]: unknown stage 'fold'; stages: extract",
        ),
        ({"function": "juggle", "steps": ["first"]}, r"function 'juggle': expected one of pour, cut"),
        ({"function": "pour", "steps": []}, r"steps: expected a list of steps"),
        (
            {"function": "pour", "steps": ["second"]},
            r"input 'first' would come from 'first', which is neither",
        ),
        ({"function": "pour", "steps": ["first", "first"]}, r"steps\[1\] \(first\): a second first step"),
        (
            {"function": "pour", "steps": [{"stage": "first", "parms": {}}]},
            r"unknown key 'parms'; keys: stage",
        ),
        (
            {"function": "pour", "steps": [{"stage": "first", "inputs": {"log": "demo"}}]},
            r"inputs: first reads no 'log'; it reads demo",
        ),
        ({"function": "pour", "steps": ["first"], "stpes": []}, r"unknown key 'stpes'"),
    ],
)
def test_a_bad_recipe_is_a_one_line_error(tmp_path: Path, doc: dict, message: str):
    with pytest.raises(ConfigError, match=message):
        load_recipe(_recipe(tmp_path, doc))


def test_a_bad_param_in_the_recipe_names_the_file_and_step(tmp_path: Path, demo: Path):
    path = _recipe(tmp_path, {"function": "pour", "steps": [{"stage": "first", "params": {"repeat": "2"}}]})
    with pytest.raises(ConfigError, match=r"tags.yaml: first: repeat: expected an integer, got '2'"):
        run_recipe(load_recipe(path), {"demo": demo}, tmp_path / "out")


def test_a_missing_input_or_unbuilt_stage_is_an_error_before_anything_runs(
    tmp_path: Path, demo: Path, tags: Path, monkeypatch: pytest.MonkeyPatch
):
    with pytest.raises(InputError, match=r"step first reads the demo log; pass --demo FILE.mcap"):
        run_recipe(load_recipe(tags), {"demo": None}, tmp_path / "out")
    with pytest.raises(InputError, match=r"--demo .*nothing.mcap: no such file"):
        run_recipe(load_recipe(tags), {"demo": tmp_path / "nothing.mcap"}, tmp_path / "out")
    later = Stage("later", ("first",), "mftool.stages.later:run_later", "mftool.stages.later:LaterConfig")
    monkeypatch.setitem(STAGES, "later", later)
    path = _recipe(tmp_path, {"function": "pour", "steps": ["first", "later"]}, "later")
    with pytest.raises(ConfigError, match=r"stage 'later': mftool.stages.later is not in this build"):
        run_recipe(load_recipe(path), {"demo": demo}, tmp_path / "out")
    assert CALLS == []


def test_a_step_that_does_not_apply_is_not_run_and_neither_is_what_needs_it(
    tmp_path: Path, demo: Path, tags: Path, monkeypatch: pytest.MonkeyPatch
):
    from mftool.recipe import NotApplicable

    def not_here(source: Path, output: Path, config: TagConfig) -> TagSummary:
        raise NotApplicable("no such thing here")

    monkeypatch.setitem(STAGES, "first", Stage("first", ("demo",), not_here, TagConfig))
    result = run_recipe(load_recipe(tags), {"demo": demo}, tmp_path / "out")
    assert _statuses(result) == [NOT_RUN, NOT_RUN]
    assert [s.note for s in result.steps] == ["no such thing here", "needs first, which did not run"]


def test_recipe_is_found_by_relative_path_and_by_bare_name(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.chdir(ROOT)
    by_path, by_name = load_recipe("recipes/pour.yaml"), load_recipe("pour")
    assert by_path.path.resolve() == by_name.path.resolve() == (ROOT / "recipes" / "pour.yaml")
    with pytest.raises(ConfigError, match=r"juggle: no such recipe file; or a bare name: brush, cut, pound"):
        load_recipe("juggle")


@pytest.mark.parametrize("function", ["pour", "cut", "scoop", "brush", "pound"])
def test_each_function_has_a_recipe_of_the_whole_method(function: str):
    from mftool.recipe.runner import step_config
    from mftool.sim.physics import PhysicsConfig
    from mftool.stages.extract import ExtractConfig

    recipe = load_recipe(function)
    assert recipe.function == function
    assert [s.name for s in recipe.steps] == ["extract", "transfer", "align", "plan", "check"]
    assert recipe.step("check").inputs == {"scene": "scene", "plan": "plan"}
    assert isinstance(step_config(recipe, recipe.step("extract")), ExtractConfig)
    assert isinstance(step_config(recipe, recipe.step("check")), PhysicsConfig)


def test_cli_prints_the_summary_table_and_json(tmp_path: Path, demo: Path, tags: Path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(tags), "--demo", str(demo), "-o", str(out), "-p", "second.suffix=?"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"tags (pour) in {out}"
    assert lines[1].split() == ["step", "status", "seconds", "figures"]
    assert lines[3].split()[:2] == ["first", "ran"] and lines[3].endswith("text pour!, scale 1")
    assert lines[4].split()[:2] == ["second", "ran"] and "text pour!?" in lines[4]
    assert main(["run", str(tags), "--demo", str(demo), "-o", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [(s["step"], s["status"]) for s in doc["steps"]] == [("first", "skipped"), ("second", "ran")]
    assert doc["recipe"] == "tags" and doc["function"] == "pour"


def test_cli_errors_are_one_line(tmp_path: Path, demo: Path, tags: Path, capsys):
    assert main(["run", str(tags), "--demo", str(demo), "-o", str(tmp_path / "o"), "-p", "first.x=1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("mftool: error: -p first.x: TagConfig has no parameter")
    (tmp_path / "file").write_text("")
    assert main(["run", str(tags), "--demo", str(demo), "-o", str(tmp_path / "file")]) == 2
    assert "is a file; give a folder" in capsys.readouterr().err

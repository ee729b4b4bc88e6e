"""The built-in steps run for real through `mftool run`: extract on a sample demo, the expert's plan checked in
physics on a sample scene, and check on a scene the simulator did not make."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from mftool.cli.main import main
from mftool.log.reader import LogReader, file_sha256
from mftool.log.writer import LogWriter
from mftool.recipe import NOT_RUN, RAN, SKIPPED, NotApplicable, load_recipe, run_recipe
from mftool.recipe.sim_steps import run_check
from mftool.sim.physics import PhysicsConfig

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_logs"


def _recipe(tmp_path: Path, doc: dict) -> Path:
    path = tmp_path / "recipe.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_extract_step_runs_once_then_is_skipped(tmp_path: Path):
    demo, out = SAMPLES / "pour_demo.mcap", tmp_path / "out"
    recipe = load_recipe(_recipe(tmp_path, {"function": "pour", "steps": ["extract"]}))
    (step,) = run_recipe(recipe, {"demo": demo}, out).steps
    assert step.status == RAN and step.summary["frames"] == 77
    assert step.figures.startswith("77 frames (") and "pour t_g" in step.figures
    with LogReader(out / "extract.mcap") as r:
        assert r.read("/extract/function_plan")[0].proto.steps[0].function == "pour"
    record = json.loads((out / "extract.json").read_text())
    assert record["inputs"] == {"demo": file_sha256(demo)}
    assert record["params"]["function"] == "pour" and record["params"]["hand_backend"] == "mediapipe"
    (again,) = run_recipe(recipe, {"demo": demo}, out).steps
    assert again.status == SKIPPED and again.summary == step.summary


@pytest.fixture(scope="module")
def expert(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A recipe of the expert plan and its check on the sample pound scene, and the run's folder."""
    tmp = tmp_path_factory.mktemp("expert")
    doc = {
        "function": "pound",
        "steps": ["oracle", {"stage": "check", "inputs": {"plan": "oracle"}, "params": {"dt_s": 0.002}}],
    }
    return _recipe(tmp, doc), tmp / "out"


def test_check_step_reports_the_verdict_and_its_reason(expert: tuple[Path, Path], capsys):
    recipe, out = expert
    scene = SAMPLES / "pound_scene.mcap"
    assert main(["run", str(recipe), "--scene", str(scene), "-o", str(out), "--json"]) == 0
    oracle, check = json.loads(capsys.readouterr().out)["steps"]
    assert (oracle["status"], check["status"]) == (RAN, RAN)
    assert check["summary"]["success"] is True and "strikes drove the nail" in check["summary"]["reason"]
    assert check["figures"] == f"success: {check['summary']['reason']}"
    with LogReader(out / "check.mcap") as r:
        assert r.read("/sim/success")[0].proto.success
    assert main(["run", str(recipe), "--scene", str(scene), "-o", str(out)]) == 0
    rows = capsys.readouterr().out.splitlines()[3:]
    assert [r.split()[:2] for r in rows] == [["oracle", "skipped"], ["check", "skipped"]]
    assert rows[1].split(maxsplit=3)[3].startswith("success: ")


def test_check_is_not_run_on_a_scene_the_simulator_did_not_make(tmp_path: Path, expert: tuple[Path, Path]):
    real = tmp_path / "real_scene.mcap"
    with LogReader(SAMPLES / "pound_scene.mcap") as r, LogWriter(real) as w:
        for raw in r.iter_raw():
            if not raw.channel.topic.startswith("/gt/"):
                w.copy(raw)
    with pytest.raises(NotApplicable, match=r"real_scene\.mcap is not a simulated scene"):
        run_check(real, SAMPLES / "pound_scene.mcap", tmp_path / "check.mcap", PhysicsConfig())
    recipe, _ = expert
    result = run_recipe(load_recipe(recipe), {"scene": real}, tmp_path / "out")
    assert [s.status for s in result.steps] == [NOT_RUN, NOT_RUN]
    assert result.steps[1].note == "needs oracle, which did not run"
    assert not (tmp_path / "out" / "check.mcap").exists()


def test_check_dt_outside_the_judges_range_is_an_error(tmp_path: Path, expert: tuple[Path, Path], capsys):
    recipe, _ = expert
    argv = ["run", str(recipe), "--scene", str(SAMPLES / "pound_scene.mcap"), "-o", str(tmp_path)]
    assert main([*argv, "-p", "check.dt_s=0.01"]) == 2
    assert (
        "step check: check.dt_s 0.01: expected a time step in [0.001, 0.002] seconds"
        in capsys.readouterr().err
    )


def test_gt_extract_step_takes_no_parameters(tmp_path: Path, capsys):
    recipe = _recipe(tmp_path, {"function": "cut", "steps": ["gt_extract"]})
    argv = ["run", str(recipe), "--demo", str(SAMPLES / "cut_demo.mcap"), "-o", str(tmp_path / "out")]
    assert main(argv) == 0
    row = capsys.readouterr().out.splitlines()[3]
    assert row.split()[:2] == ["gt_extract", "ran"] and row.endswith(
        "83 frames of ground truth; cut t_g 11 t_f 49"
    )
    assert main([*argv, "-p", "gt_extract.x=1"]) == 2
    assert "-p gt_extract.x: the gt_extract stage takes no parameters" in capsys.readouterr().err

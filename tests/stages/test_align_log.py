"""`mftool align` on a transfer-shaped log (the pour sample scene, ground truth standing in for extract and
transfer):
its channels, byte-identical reruns, a plug-in evaluator whose answers are recorded, and bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mftool import backends
from mftool.errors import ConfigError
from mftool.eval.align import stand_in_transfer
from mftool.eval.gt_extract import write_gt_extract
from mftool.log.reader import LogReader
from mftool.stages.align import AlignConfig, Verdict, run_align

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_logs"
ALIGN_TOPICS = {"/align/function_keyframe", "/align/candidates"}


@pytest.fixture(scope="module")
def transfer_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("align")
    write_gt_extract(SAMPLES / "pour_demo.mcap", folder / "pour.extract.mcap")
    stand_in_transfer(
        folder / "pour.extract.mcap", SAMPLES / "pour_scene.mcap", folder / "pour.transfer.mcap"
    )
    return folder / "pour.transfer.mcap"


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "mftool.cli.main", *args], capture_output=True, text=True, env=env, cwd=ROOT
    )


def test_align_cli_writes_the_keyframe_and_every_candidate(transfer_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "pour.align.mcap"
    done = _cli("align", str(transfer_log), "-o", str(out), "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    with LogReader(transfer_log) as src, LogReader(out) as r:
        counts = r.message_counts()
        assert ALIGN_TOPICS <= set(counts)
        assert set(src.topics()) <= set(counts)  # everything carried
        assert not any(t.startswith("/gt/") for t in counts)
        (key,) = r.read("/align/function_keyframe")
        plan = r.read("/extract/function_plan")[0].proto.steps[0]
        candidates = [m.proto for m in r.read("/align/candidates")]
    assert key.proto.t_f == plan.t_f == summary["t_f"]
    assert len(candidates) == summary["candidates"] == counts["/align/candidates"]
    accepted = candidates[key.proto.accepted_candidate]
    assert accepted.valid == summary["valid"]
    assert accepted.frame.origin == key.proto.pi_func.origin
    assert all(c.evaluator == "geometric" for c in candidates)
    assert summary["symmetry"] == "of revolution"  # a bowl


def test_align_log_is_byte_identical_when_rerun(transfer_log: Path, tmp_path: Path) -> None:
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    config = AlignConfig(seed=2)
    run_align(transfer_log, a, config)
    run_align(transfer_log, b, config)
    assert a.read_bytes() == b.read_bytes()


class PlaneFirst:
    """A tiny stand-in for a VLM evaluator: it rejects the first keyframe it sees, blaming the plane, and
    accepts the next; its answers are what a VLM would say."""

    def __init__(self) -> None:
        self.seen = 0
        self.answer = None

    def __call__(self, state) -> Verdict:
        self.seen += 1
        ok = self.seen > 1
        self.answer = {"valid": ok, "said": "looks right" if ok else "the spout faces away"}
        return Verdict(ok, self.answer["said"], "" if ok else "plane", 1.0 if ok else 0.0)


def test_a_plug_in_evaluator_is_asked_and_its_answers_recorded(transfer_log: Path, tmp_path: Path) -> None:
    backends.register("keyframe_evaluator", "test-vlm", PlaneFirst)
    try:
        out = tmp_path / "vlm.align.mcap"
        summary = run_align(transfer_log, out, AlignConfig(evaluator="test-vlm"))
    finally:
        backends.unregister("keyframe_evaluator", "test-vlm")
    assert summary.valid and summary.accepted == 1 and summary.candidates == 2
    with LogReader(out) as r:
        candidates = [m.proto for m in r.read("/align/candidates")]
        answers = [m.proto for m in r.read("/align/backend_answers")]
    assert [c.primitive for c in candidates] == ["initial", "plane"]
    assert candidates[0].blamed_primitive == "plane" and candidates[0].verdict == "the spout faces away"
    assert [json.loads(a.answer_json)["valid"] for a in answers] == [False, True]
    assert all(a.backend == "test-vlm" and a.step == "keyframe_evaluator" for a in answers)
    assert [json.loads(a.request_json)["candidate"] for a in answers] == [0, 1]


def test_an_unknown_evaluator_lists_the_registered_ones(transfer_log: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="geometric"):
        run_align(transfer_log, tmp_path / "x.mcap", AlignConfig(evaluator="nope"))


def test_an_evaluator_that_blames_nothing_known_is_a_config_error(transfer_log: Path, tmp_path: Path) -> None:
    backends.register("keyframe_evaluator", "vague", lambda: lambda state: Verdict(False, "no idea", "tool"))
    try:
        with pytest.raises(ConfigError, match="blamed 'tool'"):
            run_align(transfer_log, tmp_path / "x.mcap", AlignConfig(evaluator="vague"))
    finally:
        backends.unregister("keyframe_evaluator", "vague")
    assert not (tmp_path / "x.mcap").exists()


def test_bad_input_is_one_line_naming_the_channel(tmp_path: Path) -> None:
    out = tmp_path / "out.mcap"
    done = _cli("align", str(SAMPLES / "pour_scene.mcap"), "-o", str(out))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert "[/transfer/keypoints]" in lines[0] and "pour_scene.mcap" in lines[0]
    assert not out.exists()


def test_a_bad_symmetry_option_is_one_line(transfer_log: Path, tmp_path: Path) -> None:
    done = _cli("align", str(transfer_log), "-o", str(tmp_path / "o.mcap"), "--symmetry", "round")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "--symmetry 'round'" in done.stderr

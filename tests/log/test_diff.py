"""mftool diff: per-channel counts, log times and decoded fields within tolerances; images summarised."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from google.protobuf.timestamp_pb2 import Timestamp
from mcap_samples import write_sample_log

from mftool.cli.main import main
from mftool.errors import InputError
from mftool.log import convert
from mftool.log._generated.common_pb2 import Vec3
from mftool.log._generated.function_plan_pb2 import FunctionPlan
from mftool.log._generated.functional_keypoints_pb2 import FunctionalKeypoints
from mftool.log._generated.task_pb2 import Task
from mftool.log.diff import Tolerance, diff_logs
from mftool.log.writer import LogWriter


@pytest.fixture
def pair(tmp_path: Path) -> tuple[Path, Path]:
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_sample_log(a)
    write_sample_log(b, keypoint_shift=1e-3)
    return a, b


def test_equal_logs(sample_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    path, counts = sample_log
    other = tmp_path / "again.mcap"
    write_sample_log(other, stage="another stage")
    result = diff_logs(path, other)
    assert result.equal
    assert {c.topic: c.count_a for c in result.channels} == counts
    # provenance differs, is reported, and does not make the logs unequal
    assert result.metadata_differences == ["mftool.provenance.stage: 'test' vs 'another stage'"]
    image = next(c for c in result.channels if c.topic == "/camera/color").image
    assert image.shape_a == [120, 160, 3] and image.dtype_a == "uint8" and image.max_abs_pixel_diff == 0


def test_one_changed_value_is_caught(pair: tuple[Path, Path]) -> None:
    a, b = pair
    result = diff_logs(a, b)
    assert not result.equal
    (kp,) = [c for c in result.channels if not c.equal]
    assert kp.topic == "/extract/keypoints"
    assert kp.messages_differing == 1 and kp.first_path == "[5].p_func.x"
    assert kp.max_abs_diff == pytest.approx(1e-3, rel=1e-6)
    assert kp.log_times_differing == 0 and kp.count_a == kp.count_b


def test_atol_and_rtol_tolerate_a_small_change(pair: tuple[Path, Path]) -> None:
    a, b = pair
    assert diff_logs(a, b, tolerance=Tolerance(atol=2e-3)).equal
    assert not diff_logs(a, b, tolerance=Tolerance(atol=5e-4)).equal
    assert diff_logs(a, b, tolerance=Tolerance(atol=0.0, rtol=1.0)).equal
    with pytest.raises(InputError, match="tolerances must be >= 0"):
        Tolerance(atol=-1.0)


def test_cli_exit_codes(pair: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = pair
    assert main(["diff", str(a), str(a)]) == 0
    assert "logs are equal" in capsys.readouterr().out
    assert main(["diff", str(a), str(b)]) == 1
    out = capsys.readouterr().out
    assert "DIFFERS" in out and "[5].p_func.x" in out
    assert main(["diff", str(a), str(b), "--atol", "1e-2"]) == 0
    capsys.readouterr()
    assert main(["diff", str(a), str(b), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["equal"] is False and doc["atol"] == 1e-6
    assert main(["diff", str(a), str(tmp_path / "missing.mcap")]) == 2
    assert "no such file" in capsys.readouterr().err


def _image_log(path: Path, frames: list[np.ndarray], fmt: str | None = None) -> None:
    with LogWriter(path) as w:
        for i, img in enumerate(frames):
            msg = convert.raw_image(img, "rgb8", i) if fmt is None else convert.compressed_image(img, fmt, i)
            w.write("/camera/color", msg, i)


@pytest.mark.parametrize("fmt", [None, "png"])
def test_images_are_decoded_and_summarised(tmp_path: Path, fmt: str | None) -> None:
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 200, (8, 10, 3), dtype=np.uint8) for _ in range(2)]
    changed = [f.copy() for f in frames]
    changed[1][2, 3] += np.array([7, 0, 1], np.uint8)
    changed[1][4, 4, 2] += 3
    _image_log(tmp_path / "a.mcap", frames, fmt)
    _image_log(tmp_path / "b.mcap", changed, fmt)
    (ch,) = diff_logs(tmp_path / "a.mcap", tmp_path / "b.mcap").channels
    assert not ch.equal and ch.messages_differing == 1 and ch.first_path == "[1].data"
    assert ch.image.max_abs_pixel_diff == 7 and ch.max_abs_diff == 7
    assert ch.image.fraction_pixels_differing == pytest.approx(2 / (2 * 8 * 10))
    assert diff_logs(tmp_path / "a.mcap", tmp_path / "b.mcap", tolerance=Tolerance(atol=7)).equal


def test_counts_log_times_and_repeated_fields(tmp_path: Path) -> None:
    def plan(path: Path, steps: int, t_ns: int, extra: bool) -> None:
        with LogWriter(path) as w:
            msg = FunctionPlan(source="test")
            for i in range(steps):
                msg.steps.add(function="pour", t_0=i, t_g=i + 1, t_f=i + 2)
            w.write("/extract/function_plan", msg, t_ns)
            if extra:
                w.write("/extract/function_plan", msg, t_ns + 1)

    plan(tmp_path / "a.mcap", 2, 0, extra=False)
    plan(tmp_path / "b.mcap", 3, 5, extra=True)
    (ch,) = diff_logs(tmp_path / "a.mcap", tmp_path / "b.mcap").channels
    assert (ch.count_a, ch.count_b) == (1, 2)
    assert ch.log_times_differing == 1 and ch.first_log_time_index == 0
    assert ch.first_path == "[0].steps" and "length 2 vs 3" in ch.first_detail


def test_large_integers_compare_exactly(tmp_path: Path) -> None:
    """2**60 and 2**60 + 1 are the same float64: integer fields must not go through float."""
    for name, seconds in (("a", 2**60), ("b", 2**60 + 1)):
        with LogWriter(tmp_path / f"{name}.mcap") as w:
            w.write("/task", Task(text="pour", timestamp=Timestamp(seconds=seconds)), 0)
    (ch,) = diff_logs(tmp_path / "a.mcap", tmp_path / "b.mcap").channels
    assert not ch.equal and ch.first_path == "[0].timestamp.seconds" and ch.max_abs_diff == 1


def test_nan_equals_only_nan(tmp_path: Path) -> None:
    for name, x in (("a", float("nan")), ("b", float("nan")), ("c", 0.0)):
        with LogWriter(tmp_path / f"{name}.mcap") as w:
            w.write("/extract/keypoints", FunctionalKeypoints(p_func=Vec3(x=x)), 0)
    assert diff_logs(tmp_path / "a.mcap", tmp_path / "b.mcap").equal
    (ch,) = diff_logs(tmp_path / "a.mcap", tmp_path / "c.mcap").channels
    assert not ch.equal and ch.first_path == "[0].p_func.x"


def test_equal_infinities_are_equal(tmp_path: Path) -> None:
    """A rejected grasp candidate scores -inf in both runs: -inf - -inf is NaN, yet the logs are equal."""
    for name, x in (("a", -float("inf")), ("b", -float("inf")), ("c", float("inf"))):
        with LogWriter(tmp_path / f"{name}.mcap") as w:
            w.write("/extract/keypoints", FunctionalKeypoints(p_func=Vec3(x=x)), 0)
    assert diff_logs(tmp_path / "a.mcap", tmp_path / "b.mcap").equal
    (ch,) = diff_logs(tmp_path / "a.mcap", tmp_path / "c.mcap").channels
    assert not ch.equal and ch.first_path == "[0].p_func.x"


def test_raw_and_compressed_images_compare_by_pixels(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    frames = [rng.integers(0, 256, (6, 8, 3), dtype=np.uint8)]
    _image_log(tmp_path / "raw.mcap", frames)
    _image_log(tmp_path / "png.mcap", frames, "png")
    (ch,) = diff_logs(tmp_path / "raw.mcap", tmp_path / "png.mcap").channels
    assert (ch.schema_a, ch.schema_b) == ("foxglove.RawImage", "foxglove.CompressedImage")
    assert not ch.equal  # the schemas differ...
    assert ch.image.max_abs_pixel_diff == 0 and ch.messages_differing == 0  # ...but PNG is lossless


def test_a_channel_can_have_a_tolerance_of_its_own(
    pair: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b = pair  # b's /extract/keypoints moved by 1 mm
    tight = Tolerance(atol=0.0)
    assert not diff_logs(a, b, tolerance=tight).equal
    assert diff_logs(a, b, tolerance=tight, topic_tolerances={"/extract/keypoints": Tolerance(2e-3)}).equal
    assert not diff_logs(a, b, topic_tolerances={"/camera/color": Tolerance(1.0)}).equal
    assert main(["diff", str(a), str(b), "--atol", "0", "--topic-atol", "/extract/keypoints=2e-3"]) == 0
    assert "/extract/keypoints: atol 0.002" in capsys.readouterr().out
    assert main(["diff", str(a), str(b), "--topic-atol", "/extract/keypoints"]) == 2
    assert "expected TOPIC=ATOL" in capsys.readouterr().err

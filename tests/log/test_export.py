"""mftool export json: one JSON line per decoded message, pixels summarised, for scripts and jq."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mftool.cli.main import main
from mftool.errors import InputError
from mftool.log import convert
from mftool.log._generated.task_pb2 import Task
from mftool.log.export import export_json, export_json_file
from mftool.log.writer import LogWriter


def _lines(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines()]


def test_every_line_parses(sample_log: tuple[Path, dict[str, int]]) -> None:
    path, counts = sample_log
    out = io.StringIO()
    assert export_json(path, out) == counts
    records = _lines(out.getvalue())
    assert len(records) == sum(counts.values())
    assert all(set(r) == {"topic", "log_time_ns", "schema", "message"} for r in records)
    assert [r["log_time_ns"] for r in records] == sorted(r["log_time_ns"] for r in records)
    kp = next(r for r in records if r["topic"] == "/extract/keypoints")
    assert kp["schema"] == "mftool.FunctionalKeypoints"
    assert kp["message"]["frame_index"] == 0  # zero values are printed, with proto field names
    assert set(kp["message"]["p_func"]) == {"x", "y", "z"}


def test_pixels_are_summarised_not_dumped(sample_log: tuple[Path, dict[str, int]]) -> None:
    path, _ = sample_log
    out = io.StringIO()
    export_json(path, out, ["/camera/color", "/masks"])
    records = _lines(out.getvalue())
    image = next(r for r in records if r["topic"] == "/camera/color")["message"]
    assert "data" not in image
    assert image["image"] == {"width": 160, "height": 120, "encoding": "rgb8", "bytes": 160 * 120 * 3}
    mask = next(r for r in records if r["topic"] == "/masks")["message"]
    assert mask["mask"] == {"bytes": 20, "object_pixels": 6}
    assert len(out.getvalue()) < 10_000


def test_compressed_image_summary(tmp_path: Path) -> None:
    path = tmp_path / "c.mcap"
    with LogWriter(path) as w:
        w.write("/camera/color", convert.compressed_image(np.zeros((6, 9, 3), np.uint8), "png", 0), 0)
    out = io.StringIO()
    export_json(path, out)
    (record,) = _lines(out.getvalue())
    summary = record["message"]["image"]
    assert (summary["width"], summary["height"], summary["format"]) == (9, 6, "png")
    assert summary["bytes"] > 0


def test_cli_stdout_file_and_unknown_topic(
    sample_log: tuple[Path, dict[str, int]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, counts = sample_log
    assert main(["export", "json", str(path), "--topic", "/task"]) == 0
    (task,) = _lines(capsys.readouterr().out)
    assert task["message"]["text"] == "pour water" and task["message"]["functions"] == ["pour"]
    out = tmp_path / "out.jsonl"
    assert main(["export", "json", str(path), "-o", str(out)]) == 0
    assert len(_lines(out.read_text())) == sum(counts.values())
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    assert main(["export", "json", str(path), "--topic", "/nope"]) == 2
    err = capsys.readouterr().err
    assert "no channel /nope" in err and "/camera/color" in err
    with pytest.raises(InputError, match="overwrite the input"):
        export_json_file(path, path)


@pytest.mark.slow
def test_reader_closing_the_pipe_early_is_not_an_error(tmp_path: Path) -> None:
    """Regression: `mftool export json LOG | head -1` ended in a BrokenPipeError traceback."""
    path = tmp_path / "long.mcap"
    with LogWriter(path) as w:
        for i in range(2000):  # about 200 kB of JSON, more than a pipe holds
            w.write("/task", Task(text="pour the water into the bowl " * 3), i)
    proc = subprocess.Popen(
        [sys.executable, "-m", "mftool.cli.main", "export", "json", str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    first = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0
    assert json.loads(first)["topic"] == "/task"
    assert "Traceback" not in err and "BrokenPipe" not in err

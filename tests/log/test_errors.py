"""Damaged logs give one clear line naming the file, never a traceback; doctor and --recover handle them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap_samples import chunk_spans, run_cli

from mftool.cli.main import main
from mftool.errors import LogError
from mftool.log._generated.task_pb2 import Task
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter


def _variants(path: Path) -> dict[str, bytes]:
    data = path.read_bytes()
    first, second = chunk_spans(path)
    flipped = bytearray(data)
    flipped[(first.data_start + first.end) // 2] ^= 0x01
    summary_flip = bytearray(data)
    summary_flip[len(data) - 100] ^= 0x01  # inside the summary offsets, before the 37-byte footer + magic
    return {
        "summary-flip": bytes(summary_flip),
        "cut-in-chunk": data[: (second.start + second.end) // 2],
        "cut-in-summary": data[: len(data) - 150],
        "bit-flip": bytes(flipped),
        "empty": b"",
    }


EXPECTED = {
    "summary-flip": "corrupt: summary CRC mismatch",
    "cut-in-chunk": "truncated or unfinished",
    "cut-in-summary": "truncated or unfinished",
    "bit-flip": "corrupt: CRC check failed",
    "empty": "empty file",
}


CLI_CASES = ("cut-in-chunk", "cut-in-summary", "bit-flip", "empty")


@pytest.mark.slow
def test_damaged_logs_through_the_cli(
    sample_log: tuple[Path, dict[str, int]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, _ = sample_log
    variants = _variants(path)
    bad = {name: tmp_path / f"{name}.mcap" for name in CLI_CASES}
    for name, p in bad.items():
        p.write_bytes(variants[name])
    rec = tmp_path / "recovered.mcap"
    *infos, recovery = run_cli(
        *(["info", str(p)] for p in bad.values()),
        ["doctor", "--recover", str(bad["bit-flip"]), "-o", str(rec), "--json"],
    )
    for name, info in zip(CLI_CASES, infos, strict=True):
        assert info.returncode == 2, name
        assert info.stdout == ""
        assert info.stderr.startswith(f"mftool: error: {bad[name]}: {EXPECTED[name]}"), info.stderr
        assert info.stderr.count("\n") == 1 and "Traceback" not in info.stderr, info.stderr
        # doctor in-process (tests/log/test_doctor.py checks what it finds): exit 1, problems listed.
        assert main(["doctor", str(bad[name]), "--json"]) == 1, name
        assert json.loads(capsys.readouterr().out)["problems"], name
        assert bad[name].read_bytes() == variants[name]  # inputs are never modified

    assert recovery.returncode == 0, recovery.stderr
    assert json.loads(recovery.stdout)["recovered"] == chunk_spans(path)[1].counts
    assert main(["doctor", str(rec)]) == 0


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_reader_raises_one_line_log_errors(
    sample_log: tuple[Path, dict[str, int]], tmp_path: Path, name: str
) -> None:
    path, _ = sample_log
    bad = tmp_path / f"{name}.mcap"
    bad.write_bytes(_variants(path)[name])
    with pytest.raises(LogError) as err:
        with LogReader(bad) as r:
            list(r.iter_messages())
    assert str(err.value).startswith(f"{bad}: {EXPECTED[name]}") and "\n" not in str(err.value)


def test_undecompressable_chunk_is_a_log_error(tmp_path: Path) -> None:
    """Regression: a chunk zstd cannot decompress raised zstandard.ZstdError (a traceback), not a LogError."""
    path = tmp_path / "s.mcap"
    with LogWriter(path) as w:
        for i in range(50):
            w.write("/task", Task(text="pour the water " * 10, functions=["pour"] * 5), i)
    (chunk,) = chunk_spans(path)
    data = bytearray(path.read_bytes())
    data[chunk.data_start] ^= 0xFF  # the zstd frame magic
    path.write_bytes(bytes(data))
    with pytest.raises(LogError, match="does not decompress"):
        with LogReader(path) as r:
            list(r.iter_messages())


def test_missing_folder_foreign_and_missing_channel(tmp_path: Path) -> None:
    with pytest.raises(LogError, match="no such file"):
        LogReader(tmp_path / "nope.mcap")
    with pytest.raises(LogError, match="is a folder"):
        LogReader(tmp_path)
    foreign = tmp_path / "notes.mcap"
    foreign.write_text("not a log at all\n")
    with pytest.raises(LogError, match="not an MCAP log"):
        LogReader(foreign)
    good = tmp_path / "good.mcap"
    with LogWriter(good) as w:
        w.write("/task", Task(text="pour"), 0)
    with LogReader(good) as r, pytest.raises(LogError, match=r"\[/camera/color\]: channel missing or empty"):
        r.read("/camera/color")

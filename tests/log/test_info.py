"""mftool info: channels, counts, time range, schemas, provenance, size and compression of a log."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap_samples import FRAME_NS, N_FRAMES, chunk_spans

from mftool.cli.main import main
from mftool.errors import LogError
from mftool.log.info import format_table, log_info


def test_info_reports_what_the_log_holds(sample_log: tuple[Path, dict[str, int]]) -> None:
    path, counts = sample_log
    info = log_info(path)
    assert {c.topic: c.message_count for c in info.channels} == counts
    assert info.message_count == sum(counts.values())
    assert (info.start_ns, info.end_ns) == (0, (N_FRAMES - 1) * FRAME_NS)
    assert info.duration_s == pytest.approx((N_FRAMES - 1) * FRAME_NS / 1e9)
    color = next(c for c in info.channels if c.topic == "/camera/color")
    assert (color.schema, color.encoding, color.frame_id, color.units) == (
        "foxglove.RawImage",
        "protobuf",
        "camera",
        "8-bit RGB",
    )
    assert [s.name for s in info.schemas] == [
        "foxglove.RawImage",
        "mftool.FunctionalKeypoints",
        "mftool.ObjectMask",
        "mftool.Task",
    ]
    assert all(s.size_bytes > 0 for s in info.schemas)
    assert info.compression == ["zstd"]
    assert info.size_bytes == path.stat().st_size
    assert info.provenance["stage"] == "test" and info.provenance["params"] == {"seed": 0}


def test_info_cli_table_and_json(
    sample_log: tuple[Path, dict[str, int]], capsys: pytest.CaptureFixture[str]
) -> None:
    path, counts = sample_log
    assert main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("topic"))
    # aligned: every cell of the messages column starts where its header does
    col = lines[header].index("messages")
    for line in lines[header + 2 : header + 2 + len(counts)]:
        topic = line.split()[0]
        assert line[col:].split()[0] == str(counts[topic])
    assert "provenance" in text and "zstd" in text
    assert main(["info", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {c["topic"]: c["message_count"] for c in doc["channels"]} == counts
    assert doc["duration_s"] == pytest.approx((N_FRAMES - 1) * FRAME_NS / 1e9)


def test_format_table_aligns_columns() -> None:
    table = format_table(("a", "long header"), [("wide cell", 1), ("x", 22)])
    lines = table.splitlines()
    assert lines[0] == "a          long header"
    assert lines[1] == "---------  -----------"
    assert lines[3] == "x          22"


def test_info_checks_the_data_section_crc(sample_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    """A damaged record length is invisible to the indexed reader (it seeks past it); the data CRC is not."""
    path, _ = sample_log
    first, _ = chunk_spans(path)
    data = bytearray(path.read_bytes())
    data[first.start + 1 + 6] ^= 0x01
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(LogError, match="data section CRC mismatch"):
        log_info(bad)

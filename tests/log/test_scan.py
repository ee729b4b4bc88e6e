"""The record walk under doctor and --recover: every complete message once, in file order."""

from __future__ import annotations

from pathlib import Path

from mcap_samples import chunk_spans

from mftool.log.reader import LogReader
from mftool.log.scan import Problem, scan_log


def test_walk_sees_every_message_once_in_file_order(sample_log: tuple[Path, dict[str, int]]) -> None:
    path, counts = sample_log
    seen: list[tuple[str, str, int]] = []
    scan = scan_log(
        path, on_message=lambda schema, ch, msg: seen.append((ch.topic, schema.name, msg.log_time))
    )
    assert scan.problems == [] and scan.chunks == 2 and scan.damaged_chunks == 0
    assert scan.header and scan.footer is not None and scan.statistics is not None
    with LogReader(path) as r:
        expected = [(m.topic, m.schema_name, m.log_time_ns) for m in r.iter_messages()]
    assert sorted(seen) == sorted(expected)
    assert seen[0][0] == "/task"  # file order: the task was written first
    assert scan.by_topic(scan.counts) == counts


def test_damaged_chunk_messages_are_counted_as_lost(
    sample_log: tuple[Path, dict[str, int]], tmp_path: Path
) -> None:
    path, _ = sample_log
    first, second = chunk_spans(path)
    data = bytearray(path.read_bytes())
    data[second.data_start + 10] ^= 0x80
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    scan = scan_log(bad)
    assert scan.damaged_chunks == 1
    assert scan.by_topic(scan.lost) == second.counts
    assert scan.by_topic(scan.counts) == first.counts
    assert str(scan.problems[0]).startswith(f"offset {second.start}: damaged chunk skipped")


def test_foreign_file_is_not_walked(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    path.write_bytes(b"PK\x03\x04 a zip, not a log" * 3)
    scan = scan_log(path)
    assert not scan.magic and scan.counts == {}
    assert scan.problems == [Problem("bad magic: not an MCAP file, or its start is damaged", 0)]

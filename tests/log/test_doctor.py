"""mftool doctor: what is wrong with a damaged log, and --recover salvaging every complete message."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap_samples import add_counts, chunk_spans

from mftool.cli.main import main
from mftool.errors import LogError
from mftool.log._generated.task_pb2 import Task
from mftool.log.doctor import check_log
from mftool.log.reader import LogReader
from mftool.log.recover import recover_log
from mftool.log.writer import LogWriter


def _damaged(tmp_path: Path, name: str, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


def _recovered_counts(path: Path) -> dict[str, int]:
    with LogReader(path) as r:
        return r.message_counts()


def test_healthy_log(sample_log: tuple[Path, dict[str, int]]) -> None:
    path, counts = sample_log
    report = check_log(path)
    assert report.healthy, report.problems
    assert report.messages == report.expected_messages == counts
    assert (report.summary_crc, report.data_crc) == ("ok", "ok")
    assert report.chunks == 2 and report.damaged_chunks == 0
    assert set(report.schemas.values()) == {"decodable"}


def test_cut_in_the_middle_of_a_chunk(sample_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    path, _ = sample_log
    first, second = chunk_spans(path)
    cut = (second.start + second.end) // 2
    bad = _damaged(tmp_path, "cut.mcap", path.read_bytes()[:cut])
    report = check_log(bad)
    assert not report.healthy and not report.footer and not report.summary
    (problem,) = report.problems
    assert problem.offset == second.start and "cut off" in problem.what
    assert report.messages == first.counts

    out = recover_log(bad, tmp_path / "rec.mcap")
    assert out.recovered == first.counts
    assert check_log(tmp_path / "rec.mcap").healthy
    assert _recovered_counts(tmp_path / "rec.mcap") == first.counts


def test_cut_in_the_summary(sample_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    path, counts = sample_log
    data = path.read_bytes()
    bad = _damaged(tmp_path, "cut.mcap", data[: len(data) - 200])
    report = check_log(bad)
    assert not report.footer and report.data_crc == "ok"
    assert report.messages == counts and len(report.problems) == 1

    out = recover_log(bad, tmp_path / "rec.mcap")
    assert out.recovered == counts and out.lost == {}
    assert "mftool.provenance" in out.metadata
    with LogReader(tmp_path / "rec.mcap") as r:
        assert r.message_counts() == counts
        assert r.provenance()["params"] == {"seed": 0}


def test_bit_flip_inside_a_chunk(sample_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    path, counts = sample_log
    first, second = chunk_spans(path)
    data = bytearray(path.read_bytes())
    flip = (first.data_start + first.end) // 2
    data[flip] ^= 0x01
    bad = _damaged(tmp_path, "flip.mcap", bytes(data))
    report = check_log(bad)
    assert not report.healthy and report.damaged_chunks == 1
    assert report.problems[0].offset == first.start and "CRC" in report.problems[0].what
    assert report.data_crc == "MISMATCH"
    assert report.lost_messages == first.counts
    assert report.messages == second.counts
    assert any("statistics say" in p.what for p in report.problems)

    out = recover_log(bad, tmp_path / "rec.mcap")
    assert out.recovered == second.counts and out.lost == first.counts
    assert add_counts(out.recovered, out.lost) == counts
    assert _recovered_counts(tmp_path / "rec.mcap") == second.counts


def test_damaged_record_length_resumes_from_the_summary_index(
    sample_log: tuple[Path, dict[str, int]], tmp_path: Path
) -> None:
    """A flipped high byte in the first chunk's record length hides everything after it from a linear walk;
    the intact summary still says where every chunk starts."""
    path, counts = sample_log
    first, _ = chunk_spans(path)
    data = bytearray(path.read_bytes())
    data[first.start + 1 + 6] ^= 0x01  # byte 6 of the little-endian u64 length: +2**48 bytes
    bad = _damaged(tmp_path, "length.mcap", bytes(data))
    report = check_log(bad)
    assert report.problems[0].offset == first.start and "cut off" in report.problems[0].what
    assert report.data_crc == "MISMATCH" and report.summary_crc == "ok"
    assert report.messages == counts
    out = recover_log(bad, tmp_path / "rec.mcap")
    assert out.recovered == counts and "mftool.provenance" in out.metadata
    with LogReader(tmp_path / "rec.mcap") as r:
        assert r.provenance()["stage"] == "test"


def test_damaged_summary(sample_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    path, counts = sample_log
    data = bytearray(path.read_bytes())
    data[len(data) - 100] ^= 0x01
    bad = _damaged(tmp_path, "summary.mcap", bytes(data))
    report = check_log(bad)
    assert report.summary_crc == "MISMATCH" and report.data_crc == "ok"
    assert report.messages == counts
    out = recover_log(bad, tmp_path / "rec.mcap")
    assert out.recovered == counts
    assert _recovered_counts(tmp_path / "rec.mcap") == counts


def test_empty_and_foreign_files(tmp_path: Path) -> None:
    empty = _damaged(tmp_path, "empty.mcap", b"")
    report = check_log(empty)
    assert not report.healthy and "empty file" in str(report.problems[0])
    with pytest.raises(LogError, match="empty file"):
        recover_log(empty, tmp_path / "rec.mcap")
    text = _damaged(tmp_path, "notes.mcap", b"hello, not a log\n" * 4)
    assert not check_log(text).magic
    with pytest.raises(LogError, match="bad magic"):
        recover_log(text, tmp_path / "rec.mcap")
    assert not (tmp_path / "rec.mcap").exists()


def test_cli_exit_codes_and_json(
    sample_log: tuple[Path, dict[str, int]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, counts = sample_log
    assert main(["doctor", str(path)]) == 0
    assert "healthy" in capsys.readouterr().out
    bad = _damaged(tmp_path, "cut.mcap", path.read_bytes()[:-100])
    assert main(["doctor", str(bad), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["healthy"] is False and doc["footer"] is False and doc["messages"] == counts
    assert main(["doctor", "--recover", str(bad), "-o", str(tmp_path / "rec.mcap")]) == 0
    out = capsys.readouterr().out
    assert f"recovered {sum(counts.values())} messages" in out and "/camera/color" in out
    assert main(["doctor", "--recover", str(bad)]) == 2
    assert "needs -o FILE" in capsys.readouterr().err


def test_undecodable_message_is_reported(tmp_path: Path) -> None:
    path = tmp_path / "junk.mcap"
    with LogWriter(path) as w:
        w.write("/task", Task(text="ok"), 0)
        w.write_raw("/task", "mftool.Task", b"", {}, b"\xff\xff\xff", 1)
    report = check_log(path)
    assert report.undecodable_messages == {"/task": 1}
    assert any("do not decode" in p.what for p in report.problems)


def _ros2_bag_with_service_events(path: Path) -> Path:
    """A rosbag2 MCAP file as `ros2 bag record` writes one with service introspection on: a std_msgs/String
    topic, and a service event topic whose schema is the service definition (request --- response)."""
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    String = store.types["std_msgs/msg/String"]
    with path.open("wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="rosbag2")
        text = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data\n")
        event = w.register_schema(
            "test_msgs/srv/BasicTypes_Event",
            "ros2msg",
            b"bool bool_value\nint32 int32_value\n---\nbool bool_value\n",
        )
        chatter = w.register_channel("/chatter", "cdr", text)
        service = w.register_channel("/basic/_service_event", "cdr", event)
        for t in range(3):
            w.add_message(
                chatter, t, bytes(store.serialize_cdr(String(data=f"hi {t}"), "std_msgs/msg/String")), t
            )
            w.add_message(service, t, b"\x00\x01\x00\x00" + bytes(8), t)
        w.finish()
    return path


def test_a_sound_bag_with_schemas_mftool_cannot_decode_is_healthy_with_a_warning(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    bag = _ros2_bag_with_service_events(tmp_path / "bag.mcap")
    report = check_log(bag)
    assert report.healthy and report.problems == []
    assert (
        report.messages == {"/chatter": 3, "/basic/_service_event": 3} and report.undecodable_messages == {}
    )
    assert report.schemas["std_msgs/msg/String"] == "decodable"
    assert report.schemas["test_msgs/srv/BasicTypes_Event"].startswith("not decodable by mftool")
    (warning,) = report.warnings
    assert warning.startswith("schema test_msgs/srv/BasicTypes_Event of /basic/_service_event: mftool cannot")
    assert main(["doctor", str(bag)]) == 0
    out, err = capfd.readouterr()
    assert (
        err == ""
        and "warning: schema test_msgs/srv/BasicTypes_Event" in out
        and out.rstrip().endswith("healthy")
    )

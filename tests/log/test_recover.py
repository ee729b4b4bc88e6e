"""doctor --recover: a new, valid log from every complete message; never touching the input."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from mcap.writer import Writer
from mcap_samples import add_counts, chunk_spans, write_sample_log

from mftool.errors import InputError
from mftool.log.doctor import check_log
from mftool.log.reader import LogReader, file_sha256
from mftool.log.recover import recover_log
from mftool.log.writer import LogWriter


def _recovered_counts(path: Path) -> dict[str, int]:
    with LogReader(path) as r:
        return r.message_counts()


def test_killed_writer_is_recovered(tmp_path: Path) -> None:
    """A writer that never reached close(): everything in finished chunks comes back."""
    finished = tmp_path / "finished.mcap"
    write_sample_log(finished)
    *complete, _open = chunk_spans(finished)

    killed = tmp_path / "killed.mcap"
    writer = LogWriter(tmp_path / "never.mcap")
    with pytest.raises(RuntimeError):
        with writer:
            _write_frames_like_sample(writer, tmp_path)
            writer._stream.flush()  # what the OS has of the file when the process dies
            shutil.copyfile(writer._tmp, killed)
            raise RuntimeError("killed")
    assert not (tmp_path / "never.mcap").exists()
    report = check_log(killed)
    assert not report.healthy and not report.footer
    out = recover_log(killed, tmp_path / "rec.mcap")
    assert out.recovered == add_counts(*(c.counts for c in complete))
    assert _recovered_counts(tmp_path / "rec.mcap") == out.recovered
    assert "mftool.provenance" in out.metadata  # one naming the recovery, since the original had none


def _write_frames_like_sample(writer: LogWriter, tmp_path: Path) -> None:
    """Re-emit the sample log's messages (same order, same bytes) into an open writer."""
    src = tmp_path / "src.mcap"
    write_sample_log(src)
    with LogReader(src) as r:
        for m in r.iter_messages():
            writer.write(m.topic, m.proto, m.log_time_ns)


def test_recovery_never_overwrites_its_input(sample_log: tuple[Path, dict[str, int]]) -> None:
    path, _ = sample_log
    before = path.read_bytes()
    with pytest.raises(InputError, match="never overwrites"):
        recover_log(path, path)
    assert path.read_bytes() == before


def test_recovery_is_deterministic(sample_log: tuple[Path, dict[str, int]], tmp_path: Path) -> None:
    path, _ = sample_log
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:-300])
    recover_log(cut, tmp_path / "r1.mcap")
    recover_log(cut, tmp_path / "r2.mcap")
    assert (tmp_path / "r1.mcap").read_bytes() == (tmp_path / "r2.mcap").read_bytes()


def test_metadata_and_other_encodings(tmp_path: Path) -> None:
    """A json channel and a ROS 2 channel come through with their encodings; a schemaless one is skipped."""
    src = tmp_path / "mixed.mcap"
    with src.open("wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        json_schema = w.register_schema(name="note", encoding="jsonschema", data=b"{}")
        notes = w.register_channel(topic="/notes", message_encoding="json", schema_id=json_schema)
        ros_schema = w.register_schema(name="std_msgs/String", encoding="ros2msg", data=b"string data")
        chatter = w.register_channel(topic="/chatter", message_encoding="cdr", schema_id=ros_schema)
        bare = w.register_channel(topic="/bare", message_encoding="json", schema_id=0)
        w.add_message(notes, log_time=1, data=b'{"a": 1}', publish_time=1)
        w.add_message(chatter, log_time=2, data=b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00", publish_time=2)
        w.add_message(bare, log_time=3, data=b"{}", publish_time=3)
        w.add_metadata("calibration", {"camera": "kinect"})
        w.finish()
    out = recover_log(src, tmp_path / "rec.mcap")
    assert out.recovered == {"/chatter": 1, "/notes": 1}
    assert out.skipped_channels == {"/bare": "a channel without a schema record"}
    assert out.metadata == ["calibration", "mftool.provenance"]
    with LogReader(tmp_path / "rec.mcap") as r:
        raw = {m.channel.topic: m for m in r.iter_raw()}
        assert r.metadata()["calibration"] == {"camera": "kinect"}
        assert r.provenance()["stage"] == "doctor --recover"
        assert r.provenance()["inputs"] == {"mixed.mcap": file_sha256(src)}
    assert (raw["/chatter"].channel.message_encoding, raw["/chatter"].schema.encoding) == ("cdr", "ros2msg")
    assert raw["/chatter"].data.endswith(b"hi\x00") and raw["/notes"].channel.message_encoding == "json"
    assert check_log(tmp_path / "rec.mcap").healthy

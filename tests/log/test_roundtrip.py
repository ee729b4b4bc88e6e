"""Every message type of the registry survives LogWriter -> LogReader, and the writer's promises hold."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory
from mcap_samples import populate, write_sample_log

from mftool.errors import LogError
from mftool.log._generated.task_pb2 import Task
from mftool.log.channels import CHANNELS
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter, Provenance

#: One (topic, populated message) per registry channel and accepted type.
CASES = [(c.topic, populate(t(), seed=3 + i)) for i, c in enumerate(CHANNELS) for t in c.types]


def test_cases_cover_every_registry_type() -> None:
    names = {m.DESCRIPTOR.full_name for _, m in CASES}
    assert names == {t.DESCRIPTOR.full_name for c in CHANNELS for t in c.types}
    assert {"foxglove.RawImage", "foxglove.CompressedImage", "mftool.FunctionPlan"} <= names
    # populate really fills nested and repeated fields, so equality below means something.
    plan = next(m for _, m in CASES if m.DESCRIPTOR.full_name == "mftool.FunctionPlan")
    assert len(plan.steps) == 2 and plan.steps[1].t_f != 0 and plan.timestamp.nanos != 0


def test_round_trip_every_message_type(tmp_path: Path) -> None:
    path = tmp_path / "all.mcap"
    with LogWriter(path, provenance=Provenance("test")) as w:
        for i, (topic, msg) in enumerate(CASES):
            w.write(topic, msg, 1_000 * i)
    with LogReader(path) as r:
        got = list(r.iter_messages())
    assert len(got) == len(CASES)
    for (topic, sent), back in zip(CASES, got, strict=True):
        assert back.topic == topic
        assert type(back.proto) is type(sent)
        assert back.proto == sent, topic


def test_round_trip_without_mftool_classes(tmp_path: Path) -> None:
    """The log carries its schemas: plain mcap + mcap-protobuf decodes every message to the same bytes."""
    path = tmp_path / "all.mcap"
    with LogWriter(path) as w:
        for i, (topic, msg) in enumerate(CASES):
            w.write(topic, msg, 1_000 * i)
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = [m.decoded_message for m in reader.iter_decoded_messages()]
    for (_, sent), back in zip(CASES, decoded, strict=True):
        assert type(back).DESCRIPTOR.full_name == sent.DESCRIPTOR.full_name
        assert back.SerializeToString(deterministic=True) == sent.SerializeToString(deterministic=True)


def test_channel_metadata_carries_frame_and_units(tmp_path: Path) -> None:
    path = tmp_path / "one.mcap"
    with LogWriter(path) as w:
        w.write("/extract/keypoints", dict(CASES)["/extract/keypoints"], 0)
    with LogReader(path) as r:
        (channel,) = r.summary.channels.values()
    assert channel.metadata == {"frame_id": "target", "units": "m"}


def test_wrong_type_on_a_topic_is_a_log_error(tmp_path: Path) -> None:
    with pytest.raises(LogError, match=r"\[/camera/calibration\]: expected foxglove.CameraCalibration"):
        with LogWriter(tmp_path / "bad.mcap") as w:
            w.write("/camera/calibration", Task(text="x"), 0)
    assert list(tmp_path.iterdir()) == []


def test_exception_inside_writer_leaves_no_file_and_no_temp_file(tmp_path: Path) -> None:
    out = tmp_path / "out.mcap"
    with pytest.raises(RuntimeError, match="boom"):
        with LogWriter(out) as w:
            w.write("/task", Task(text="pour"), 0)
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_previous_log(tmp_path: Path) -> None:
    out = tmp_path / "out.mcap"
    write_sample_log(out)
    before = out.read_bytes()
    with pytest.raises(RuntimeError):
        with LogWriter(out) as w:
            w.write("/task", Task(text="other"), 0)
            raise RuntimeError("stage failed")
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["out.mcap"]


def test_two_writes_of_the_same_content_are_byte_identical(tmp_path: Path) -> None:
    write_sample_log(tmp_path / "a.mcap")
    write_sample_log(tmp_path / "b.mcap")
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_output_permissions_follow_the_umask(tmp_path: Path) -> None:
    """Regression: mkstemp made logs owner-only (0600); a finished log is as readable as any new file."""
    out = tmp_path / "out.mcap"
    with LogWriter(out) as w:
        w.write("/task", Task(text="pour"), 0)
    plain = tmp_path / "plain"
    plain.write_bytes(b"")
    assert out.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777


def test_writer_records_chunk_data_and_summary_crcs(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    write_sample_log(path)
    with path.open("rb") as f:
        records = list(StreamReader(f, emit_chunks=True, validate_crcs=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    data_end = next(r for r in records if isinstance(r, DataEnd))
    footer = next(r for r in records if isinstance(r, Footer))
    assert len(chunks) == 2 and all(c.uncompressed_crc != 0 for c in chunks)
    assert data_end.data_section_crc != 0 and footer.summary_crc != 0

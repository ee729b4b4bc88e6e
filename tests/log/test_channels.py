"""mftool channels, and docs/channels.md kept in step with the registry."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mftool.cli.main import main
from mftool.log.channels import CHANNELS
from mftool.log.info import channels_document

DOC = Path(__file__).resolve().parents[2] / "docs" / "channels.md"


def test_docs_channels_md_is_current() -> None:
    assert DOC.read_text() == channels_document(), (
        "docs/channels.md is stale; regenerate it with: mftool channels --markdown > docs/channels.md"
    )


def test_markdown_lists_every_topic(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["channels", "--markdown"]) == 0
    out = capsys.readouterr().out
    assert out == channels_document()
    rows = [line for line in out.splitlines() if line.startswith("| `/")]
    assert [r.split("`")[1] for r in rows] == [c.topic for c in CHANNELS]


def test_json_and_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["channels", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    by_topic = {r["topic"]: r for r in rows}
    assert by_topic["/camera/depth"]["schemas"] == ["foxglove.RawImage"]
    assert by_topic["/gt/scene"]["ground_truth"] is True and by_topic["/task"]["ground_truth"] is False
    assert main(["channels"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].split() == ["topic", "message", "type", "frame", "id", "units", "written", "by"]
    assert len(table) == 2 + len(CHANNELS)

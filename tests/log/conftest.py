"""Fixtures for the log-layer tests (the helpers live in mcap_samples.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap_samples import write_sample_log


@pytest.fixture
def sample_log(tmp_path: Path) -> tuple[Path, dict[str, int]]:
    path = tmp_path / "sample.mcap"
    counts = write_sample_log(path)
    return path, counts

"""The committed protobuf code is exactly what scripts/gen_schemas.py generates from schemas/."""

from __future__ import annotations

import runpy
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "mftool" / "log" / "_generated"


def test_generated_code_matches_a_fresh_generation(tmp_path: Path) -> None:
    generate = runpy.run_path(str(ROOT / "scripts" / "gen_schemas.py"))["generate"]
    written = generate(tmp_path)
    fresh = sorted(p.name for p in written)
    committed = sorted(p.name for p in GENERATED.glob("*.py"))
    assert fresh == committed, "regenerate with: .venv/bin/python scripts/gen_schemas.py"
    stale = [name for name in fresh if (tmp_path / name).read_bytes() != (GENERATED / name).read_bytes()]
    assert not stale, (
        f"stale generated code {stale}; regenerate with: .venv/bin/python scripts/gen_schemas.py"
    )
    assert len(fresh) == len(list((ROOT / "schemas" / "mftool").glob("*.proto"))) + 1

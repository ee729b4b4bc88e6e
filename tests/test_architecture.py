"""The house rules of docs/architecture.md, enforced: imports only go down, and no stage reads ground truth."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "mftool"

FLOORS = {
    "log": 1,
    "geometry": 1,
    "errors": 1,
    "functions": 1,
    "testing": 1,
    "robot": 1,
    "backends": 1,
    "ingest": 2,
    "sim": 2,
    "viz": 2,
    "perception": 2,
    "stages": 3,
    "recipe": 4,
    "eval": 4,
    "cli": 5,
}
# Packages that may read /gt/... channels: the simulator, evaluation, and the viewer (which only draws them).
GT_READERS = {"sim", "eval", "viz", "log", "cli"}


def _modules() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "_generated" not in p.parts)


def _top(path: Path) -> str:
    rel = path.relative_to(PKG).with_suffix("")
    return rel.parts[0] if rel.parts[0] != "__init__" else ""


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(node.module)
    return [m for m in out if m.startswith("mftool.")]


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_imports_only_go_down(path: Path):
    top = _top(path)
    if not top:
        return
    assert top in FLOORS, f"{path}: package {top!r} has no floor; add it to FLOORS and docs"
    for module in _imports(path):
        other = module.split(".")[1]
        assert other in FLOORS, f"{path} imports {module}, whose package has no floor"
        assert FLOORS[other] <= FLOORS[top], (
            f"{path} (floor {FLOORS[top]}) imports {module} (floor {FLOORS[other]})"
        )
        if top == "stages" and other == "stages":
            mine, theirs = path.relative_to(PKG).parts[1], module.split(".")[2]
            assert mine.removesuffix(".py") == theirs or theirs.startswith("_"), (
                f"{path}: stages never import each other"
            )
        if top == "stages":
            assert other != "sim", f"{path}: stages never import the simulator"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_no_stage_reads_ground_truth(path: Path):
    if _top(path) in GT_READERS:
        return
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            assert not node.value.startswith("/gt/"), f"{path} names a ground-truth channel {node.value!r}"

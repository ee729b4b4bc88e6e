"""The plugin registry: registration, lazy built-ins, entry points, and the message of a miss."""

from __future__ import annotations

import subprocess
import sys
from importlib import metadata

import pytest

from mftool import backends
from mftool.errors import ConfigError


class _Echo:
    def __init__(self, **options):
        self.options = options


def test_register_as_decorator_and_create_passes_options():
    @backends.register("vlm", "echo-test")
    class Echo(_Echo):
        pass

    try:
        made = backends.create("vlm", "echo-test", temperature=0.0)
        assert isinstance(made, Echo) and made.options == {"temperature": 0.0}
        assert "echo-test" in backends.names("vlm")
    finally:
        backends.unregister("vlm", "echo-test")
    assert "echo-test" not in backends.names("vlm")


def test_register_with_a_factory_argument():
    backends.register("hand", "fake-test", lambda **kw: ("fake", kw))
    try:
        assert backends.create("hand", "fake-test", k=1) == ("fake", {"k": 1})
    finally:
        backends.unregister("hand", "fake-test")


def test_builtin_hand_backend_is_listed_without_importing_it():
    code = (
        "import sys, mftool.backends as b; print(b.names('hand')); "
        "print('mftool.backends.mediapipe_hands' in sys.modules, 'ai_edge_litert' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split("\n")[:2] == ["['mediapipe']", "False False"]


def test_a_miss_lists_the_registered_names_and_how_to_add_one():
    with pytest.raises(ConfigError) as e:
        backends.create("hand", "hamer")
    msg = str(e.value)
    assert "'hand' backend named 'hamer'" in msg and "registered: mediapipe" in msg
    assert 'group "mftool.backends" named "hand:hamer"' in msg and "docs/backends.md" in msg
    with pytest.raises(ConfigError, match="registered: none"):
        backends.create("no-such-kind", "x")


def _fake_entry_points(monkeypatch, *eps: metadata.EntryPoint) -> None:
    real = metadata.entry_points

    def entry_points(**kw):
        if kw.get("group") == backends.ENTRY_POINT_GROUP:
            return metadata.EntryPoints(eps)
        return real(**kw)

    monkeypatch.setattr(backends.metadata, "entry_points", entry_points)


def test_entry_point_is_found_and_loaded_lazily(monkeypatch):
    ep = metadata.EntryPoint(name="hand:plugin", value=f"{__name__}:_Echo", group=backends.ENTRY_POINT_GROUP)
    bad_name = metadata.EntryPoint(
        name="no-colon", value=f"{__name__}:_Echo", group=backends.ENTRY_POINT_GROUP
    )
    _fake_entry_points(monkeypatch, ep, bad_name)
    assert backends.names("hand") == ["mediapipe", "plugin"]
    made = backends.create("hand", "plugin", x=2)
    assert isinstance(made, _Echo) and made.options == {"x": 2}


def test_broken_entry_point_is_a_config_error(monkeypatch):
    ep = metadata.EntryPoint(
        name="hand:broken", value="no_such_module_xyz:F", group=backends.ENTRY_POINT_GROUP
    )
    _fake_entry_points(monkeypatch, ep)
    with pytest.raises(ConfigError, match="hand:broken: entry point 'no_such_module_xyz:F' does not load"):
        backends.create("hand", "broken")


def test_missing_model_files_name_the_folder_and_the_fetch_command(tmp_path):
    with pytest.raises(ConfigError) as e:
        backends.create("hand", "mediapipe", models=tmp_path)
    assert str(tmp_path) in str(e.value) and "scripts/fetch_models.sh" in str(e.value)

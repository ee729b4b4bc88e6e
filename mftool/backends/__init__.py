"""The plugin registry: every step that can use a learned model asks here for a backend by kind and name.

A backend is made by a *factory* (a class or function) called with the step's options as keywords. Three ways
in, looked up in this order:

1. ``register(kind, name)`` as a decorator (or ``register(kind, name, factory)``) in code that has run;
2. the built-in backends below, imported only when first created, so ``import mftool.backends`` stays light;
3. a Python entry point in group ``mftool.backends`` named ``"<kind>:<name>"`` pointing at a factory, e.g. in
   a plugin's pyproject.toml::

       [project.entry-points."mftool.backends"]
       "hand:hamer" = "my_plugin.hamer:HamerHands"

   Entry points are read lazily, on the first miss of the two ways above.

Each kind has a protocol (``hand``: ``mftool.backends.hand``; ``tracker``: ``mftool.perception.track.ToolTracker``'s
constructor, ``update`` and ``finish``; ``keyframes`` and ``function_point``: the classes their defaults are,
``mftool.perception.keyframes.EvidenceKeyframes`` and ``mftool.perception.keypoints.GeometricFunctionPoint``;
``keypoint_transfer``: ``mftool.perception.correspondence.GeometricTransfer``; ``region``: no built-in, see
docs/backends.md; ``keyframe_evaluator``: ``mftool.stages.align.evaluate.GeometricEvaluator``). See
docs/backends.md.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from importlib import metadata
from typing import Any

from mftool.errors import ConfigError

ENTRY_POINT_GROUP = "mftool.backends"

# Built-ins as "module:attribute", imported on first use.
_BUILTIN: dict[tuple[str, str], str] = {
    ("hand", "mediapipe"): "mftool.backends.mediapipe_hands:MediaPipeHands",
    ("tracker", "klt-icp"): "mftool.perception.track:ToolTracker",
    ("keyframes", "evidence"): "mftool.perception.keyframes:EvidenceKeyframes",
    ("function_point", "geometric"): "mftool.perception.keypoints:GeometricFunctionPoint",
    ("keypoint_transfer", "geometric"): "mftool.perception.correspondence:GeometricTransfer",
    ("keypoint_transfer", "registered"): "mftool.perception.registration:RegisteredTransfer",
    ("keyframe_evaluator", "geometric"): "mftool.stages.align.evaluate:GeometricEvaluator",
}
_REGISTERED: dict[tuple[str, str], Callable[..., Any]] = {}


def register(kind: str, name: str, factory: Callable[..., Any] | None = None):
    """Register ``factory`` as the backend ``name`` of ``kind``; without ``factory``, a decorator that does.
    A later registration of the same kind and name replaces the earlier one (and shadows a built-in)."""

    def add(f: Callable[..., Any]) -> Callable[..., Any]:
        if not callable(f):
            raise TypeError(f"backend factory for {kind}:{name} must be callable, got {type(f).__name__}")
        _REGISTERED[(kind, name)] = f
        return f

    return add if factory is None else add(factory)


def unregister(kind: str, name: str) -> None:
    """Forget a backend added with ``register`` (for tests); built-ins and entry points stay."""
    _REGISTERED.pop((kind, name), None)


def _entry_points() -> dict[tuple[str, str], metadata.EntryPoint]:
    out = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        kind, sep, name = ep.name.partition(":")
        if sep and kind and name:
            out[(kind, name)] = ep
    return out


def names(kind: str) -> list[str]:
    """The backend names of ``kind`` that ``create`` accepts, sorted: registered, built-in and entry points."""
    keys = set(_REGISTERED) | set(_BUILTIN) | set(_entry_points())
    return sorted(n for k, n in keys if k == kind)


def _factory(kind: str, name: str) -> Callable[..., Any]:
    key = (kind, name)
    if key in _REGISTERED:
        return _REGISTERED[key]
    if key in _BUILTIN:
        module, attr = _BUILTIN[key].split(":")
        return getattr(importlib.import_module(module), attr)
    ep = _entry_points().get(key)
    if ep is None:
        known = ", ".join(names(kind)) or "none"
        raise ConfigError(
            f"no {kind!r} backend named {name!r}; registered: {known}. To add one, call "
            f"mftool.backends.register({kind!r}, {name!r}, factory) before the step runs, or declare a "
            f'Python entry point in group "{ENTRY_POINT_GROUP}" named "{kind}:{name}" pointing at a factory '
            "(see docs/backends.md)"
        )
    try:
        return ep.load()
    except Exception as e:  # a broken plugin is the user's setup, not an mftool bug
        raise ConfigError(f"backend {kind}:{name}: entry point {ep.value!r} does not load: {e}") from e


def create(kind: str, name: str, **options: Any) -> Any:
    """A new instance of the backend ``name`` of ``kind``, made by its factory with ``options``.
    Raises ConfigError when no such backend exists (the message lists the registered names)."""
    return _factory(kind, name)(**options)


__all__ = ["ENTRY_POINT_GROUP", "create", "names", "register", "unregister"]

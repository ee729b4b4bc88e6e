"""A stage's config dataclass from a recipe's parameters and ``-p STEP.PARAM=VALUE`` overrides, typed by the
dataclass's own fields (LeRobot style): an unknown parameter, or a value of the wrong type, is a one-line
:class:`~mftool.errors.ConfigError` that names it and lists what exists.

Parameters are a nested mapping: a field whose type is itself a dataclass (``ExtractConfig.track``) takes a
mapping, and an override reaches into it with a dotted name (``-p extract.track.icp_iterations=40``).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

import yaml

from mftool.errors import ConfigError

T = TypeVar("T")
NONE_WORDS = ("none", "null", "~")


@dataclass(frozen=True)
class Override:
    """One ``-p STEP.PARAM=VALUE``: the step, the parameter's dotted path, and the value as typed on the
    command line (read by the field's type when the config is built)."""

    step: str
    path: tuple[str, ...]
    text: str

    @property
    def where(self) -> str:
        return f"-p {self.step}.{'.'.join(self.path)}"


def parse_override(arg: str) -> Override:
    """``"extract.track.icp_iterations=40"`` -> Override("extract", ("track", "icp_iterations"), "40")."""
    name, eq, text = arg.partition("=")
    parts = tuple(name.strip().split("."))
    if not eq or len(parts) < 2 or not all(parts):
        raise ConfigError(f"-p {arg}: expected STEP.PARAM=VALUE, e.g. -p check.dt_s=0.004")
    return Override(parts[0], parts[1:], text.strip())


def with_override(params: Mapping[str, Any], override: Override) -> dict[str, Any]:
    """A copy of the nested mapping ``params`` with ``override`` set at its path."""

    def put(level: Mapping[str, Any], path: tuple[str, ...]) -> dict[str, Any]:
        out = dict(level)
        head, rest = path[0], path[1:]
        if rest:
            inner = out.get(head)
            out[head] = put(inner if isinstance(inner, Mapping) else {}, rest)
        else:
            out[head] = override
        return out

    return put(params, override.path)


def build_config(cls: type[T], params: Mapping[str, Any], where: str, *, prefix: str = "") -> T:
    """An instance of the dataclass ``cls`` from ``params`` (missing fields keep their defaults). ``where``
    names the parameters' source in errors (a recipe file and step); ``prefix`` is the dotted path of a
    nested config."""
    fields = {f.name for f in dataclasses.fields(cls) if f.init}
    hints = typing.get_type_hints(cls)
    values = {}
    for key, value in params.items():
        at = value.where if isinstance(value, Override) else f"{where}: {prefix}{key}"
        if key not in fields:
            raise ConfigError(f"{at}: {cls.__name__} has no parameter {key!r}; parameters: {names(cls)}")
        tp = hints[key]
        if dataclasses.is_dataclass(tp):
            if not isinstance(value, Mapping):
                raise ConfigError(f"{at}: takes {tp.__name__} parameters ({names(tp)}), not one value")
            values[key] = build_config(tp, value, where, prefix=f"{prefix}{key}.")
        else:
            values[key] = _coerce(value, tp, at)
    try:
        return cls(**values)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{where}: {prefix}{exc}") from None


def names(cls: type) -> str:
    """The parameters of the dataclass ``cls`` as one comma-separated line (nested ones as ``track.*``)."""
    hints = typing.get_type_hints(cls)
    return ", ".join(
        f"{f.name}.*" if dataclasses.is_dataclass(hints[f.name]) else f.name
        for f in dataclasses.fields(cls)
        if f.init
    )


def as_params(config: Any) -> dict[str, Any]:
    """A config dataclass as plain, JSON-ready parameters (tuples as lists), the form the cache compares."""
    return _plain(dataclasses.asdict(config))


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _coerce(value: Any, tp: Any, at: str) -> Any:
    """``value`` (a YAML value, or an :class:`Override`'s text) as the field type ``tp``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        if len(rest) < len(args) and (
            value is None or (isinstance(value, Override) and value.text.lower() in NONE_WORDS)
        ):
            return None
        return _coerce(value, rest[0], at) if len(rest) == 1 else _loaded(value)
    if isinstance(value, Override):
        value = value.text if tp is str else _loaded(value)
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{at}: {value!r} is not one of {', '.join(map(repr, args))}")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{at}: expected a list ({_type_name(tp)}), got {value!r}")
        inner = args[:1] * len(value) if len(args) == 2 and args[1] is Ellipsis else args
        if len(inner) != len(value):
            raise ConfigError(f"{at}: expected {len(inner)} values, got {len(value)}")
        return tuple(_coerce(v, t, at) for v, t in zip(value, inner, strict=True))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{at}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{at}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{at}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{at}: expected text, got {value!r}")
        return value
    return value


def _loaded(value: Any) -> Any:
    """An override's text read as YAML (``40`` an int, ``0.5`` a float, ``true`` a bool, ``[1, 2]`` a list);
    any other value as it is."""
    if not isinstance(value, Override):
        return value
    try:
        return yaml.safe_load(value.text) if value.text else ""
    except yaml.YAMLError:
        return value.text

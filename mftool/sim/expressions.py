"""Spec numbers: constants, ``[lo, hi]`` ranges drawn by shape seed, and arithmetic over parameters.

Expressions are parsed with :mod:`ast` and evaluated over a closed set of operations (no names other than
the spec's parameters and ``pi``), so a spec file cannot run code.
"""

from __future__ import annotations

import ast
import math
import operator
import zlib
from typing import Any

import numpy as np

from mftool.errors import ConfigError

_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}
_BINOPS[ast.Pow] = operator.pow
_UNOPS = {ast.USub: operator.neg, ast.UAdd: operator.pos}
_FUNCS = {"min": min, "max": max, "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan}
_FUNCS |= {
    "asin": math.asin,
    "acos": math.acos,
    "atan2": math.atan2,
    "radians": math.radians,
    "degrees": math.degrees,
}


def evaluate(expr: Any, env: dict[str, float], where: str) -> float:
    """A number, or an arithmetic expression (+ - * / **, min max sqrt sin cos tan asin acos atan2 radians degrees,
    pi) over the parameters in ``env``."""
    if isinstance(expr, bool) or not isinstance(expr, int | float | str):
        raise ConfigError(f"{where}: expected a number or an expression, found {expr!r}")
    if not isinstance(expr, str):
        return float(expr)

    def ev(node: ast.AST) -> float:
        if (
            isinstance(node, ast.Constant)
            and isinstance(node.value, int | float)
            and not isinstance(node.value, bool)
        ):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id == "pi":
                return math.pi
            if node.id not in env:
                raise ConfigError(f"{where}: unknown parameter {node.id!r} in {expr!r}")
            return env[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
            return _UNOPS[type(node.op)](ev(node.operand))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS:
            return float(_FUNCS[node.func.id](*(ev(a) for a in node.args)))
        raise ConfigError(f"{where}: unsupported expression {expr!r}")

    try:
        return ev(ast.parse(expr, mode="eval").body)
    except (SyntaxError, ZeroDivisionError, OverflowError, ValueError, TypeError) as exc:
        raise ConfigError(f"{where}: cannot evaluate {expr!r}: {exc}") from exc


def vector(raw: Any, n: int, env: dict[str, float], where: str) -> tuple[float, ...]:
    if not isinstance(raw, list) or len(raw) != n:
        raise ConfigError(f"{where}: expected a list of {n} values, found {raw!r}")
    return tuple(evaluate(x, env, where) for x in raw)


def draw_params(doc: dict[str, Any], name: str, shape_seed: int, where: str) -> dict[str, float]:
    """The spec's ``params`` with every ``[lo, hi]`` range drawn uniformly, in file order, from
    ``default_rng([shape_seed, crc32(name)])``; other entries are numbers or expressions over earlier ones."""
    rng = np.random.default_rng([int(shape_seed), zlib.crc32(name.encode())])
    env: dict[str, float] = {}
    raw = doc.get("params") or {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: `params` must be a mapping")
    for key, value in raw.items():
        if isinstance(value, list):
            lo, hi = vector(value, 2, env, f"{where} params.{key}")
            if hi < lo:
                raise ConfigError(f"{where} params.{key}: range [{lo}, {hi}] is empty")
            env[str(key)] = float(rng.uniform(lo, hi))
        else:
            env[str(key)] = evaluate(value, env, f"{where} params.{key}")
    return env

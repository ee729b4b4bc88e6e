import math

import pytest

from mftool.errors import ConfigError
from mftool.sim.expressions import draw_params, evaluate, vector


def test_evaluate_does_arithmetic_over_parameters():
    env = {"r": 0.04, "h": 0.1}
    assert evaluate(0.5, env, "w") == 0.5
    assert evaluate("r - h / 4", env, "w") == pytest.approx(0.015)
    assert evaluate("degrees(asin(0.5)) + max(1, r) ** 2", env, "w") == pytest.approx(31.0)
    assert evaluate("-2 * pi * r", env, "w") == pytest.approx(-2 * math.pi * 0.04)
    assert vector([1, "r", "2 * h"], 3, env, "w") == (1.0, 0.04, 0.2)


@pytest.mark.parametrize(
    ("expr", "message"),
    [
        ("__import__('os')", "unsupported expression"),
        ("r.real", "unsupported expression"),
        ("[1, 2]", "unsupported expression"),
        ("q + 1", "unknown parameter 'q'"),
        ("1 / 0", "cannot evaluate"),
        ("asin(2)", "cannot evaluate"),
        ("9.0 ** 9.0 ** 9.0", "cannot evaluate"),
        ("r +", "cannot evaluate"),
        (True, "expected a number"),
    ],
)
def test_evaluate_refuses_anything_but_arithmetic(expr, message):
    with pytest.raises(ConfigError, match=message):
        evaluate(expr, {"r": 1.0}, "spec.yaml params.x")


def test_draw_params_draws_ranges_in_order_from_seed_and_name():
    doc = {"params": {"a": [0.0, 1.0], "b": "2 * a", "c": [10, 20], "d": 3}}
    p0 = draw_params(doc, "mug", 0, "w")
    assert p0 == draw_params(doc, "mug", 0, "w")
    assert 0 <= p0["a"] <= 1 and p0["b"] == 2 * p0["a"] and 10 <= p0["c"] <= 20 and p0["d"] == 3
    assert draw_params(doc, "mug", 1, "w")["a"] != p0["a"]
    assert draw_params(doc, "knife", 0, "w")["a"] != p0["a"]  # tools with the same seed are not correlated
    with pytest.raises(ConfigError, match=r"params\.c: range \[20.0, 10.0\] is empty"):
        draw_params({"params": {"c": [20, 10]}}, "mug", 0, "w")

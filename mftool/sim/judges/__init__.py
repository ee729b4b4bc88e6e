"""The judges of ``mftool sim check``: one module per function, each an observer of the physics run that
decides from its outcome whether the function was performed (see each module for its conditions)."""

from mftool.sim.judges import brush, cut, pound, pour, scoop
from mftool.sim.judges.trace import Observer

#: The judge of each function, by name.
JUDGES: dict[str, type[Observer]] = {
    "pour": pour.Judge,
    "cut": cut.Judge,
    "scoop": scoop.Judge,
    "brush": brush.Judge,
    "pound": pound.Judge,
}
#: Per function, the metrics its judge compares with a threshold and each threshold: a figure over its
#: threshold is the verdict's margin.
THRESHOLDS: dict[str, dict[str, float]] = {
    "pour": pour.THRESHOLDS,
    "cut": cut.THRESHOLDS,
    "scoop": scoop.THRESHOLDS,
    "brush": brush.THRESHOLDS,
    "pound": pound.THRESHOLDS,
}
#: Per function, the metrics its judge bounds from above and each bound: the bound over the figure is the
#: verdict's margin.
CEILINGS: dict[str, dict[str, float]] = {"pour": pour.CEILINGS}


def margins(function: str, metrics: dict[str, float]) -> dict[str, float]:
    """How far each judged figure in ``metrics`` (name -> value) of a ``function`` report clears its bar: the
    figure over its threshold (THRESHOLDS), or its ceiling over the figure (CEILINGS; inf at 0). A verdict
    passes with every margin >= 1."""
    out = {n: metrics[n] / t for n, t in THRESHOLDS[function].items() if n in metrics}
    for n, c in CEILINGS.get(function, {}).items():
        if n in metrics:
            out[n] = c / metrics[n] if metrics[n] > 0 else float("inf")
    return out

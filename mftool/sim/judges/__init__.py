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

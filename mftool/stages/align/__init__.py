"""Stage 2b, function keyframe alignment (paper section 3.3): ``stage`` holds the typed function
(:func:`align`), ``primitives`` the three interaction primitives, ``evaluate`` the state evaluator,
``symmetry`` the target's symmetry repositioning, ``log`` the channel adapter (:func:`run_align`,
``mftool align``)."""

from mftool.stages.align.evaluate import GeometricEvaluator, KeyframeState, Verdict
from mftool.stages.align.log import AlignSummary, read_inputs, run_align
from mftool.stages.align.primitives import Goal, Spread, compose
from mftool.stages.align.stage import (
    AlignConfig,
    AlignInputs,
    Alignment,
    Candidate,
    align,
    initial_frame,
    keyframe_state,
)

__all__ = [
    "AlignConfig",
    "AlignInputs",
    "AlignSummary",
    "Alignment",
    "Candidate",
    "GeometricEvaluator",
    "Goal",
    "KeyframeState",
    "Spread",
    "Verdict",
    "align",
    "compose",
    "initial_frame",
    "keyframe_state",
    "read_inputs",
    "run_align",
]

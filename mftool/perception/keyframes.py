"""The function plan (paper section 3.2): keyframes t_0 < t_g < t_f per function step, from evidence curves.

The paper discovers keyframes with VideoCLIP. The default here reads them off the tool's motion and its
contact with the hand and the target, and keeps the curves it read them from (:class:`Evidence`, the stage's
/extract/evidence) so a viewer can show why each keyframe was chosen:

- a *use* is an episode between two rests of the tool (still, at its rest height, upright and not in the
  hand: a tool that starts on the target dwells there in the hand mid-use); t_g is where
  the tool starts to move (the hand has closed on it: the hand-tool distance says how sure that is, and
  no hand falls back to the motion onset alone; the onset is read from the rising side of the first move's
  speed, which holds when the lift runs on into the carry), t_end where it rests again;
- t_f, per function: pour, the end of the tilt up to the pour (the start of the dwell at the peak tilt);
  cut, brush, scoop, the end of the descent onto or into the target (the stroke or dip starts there);
  pound, the first strike (the bottom of the first fast drop of the lifted tool onto the target, read off
  the unsmoothed height: at 5 fps a strike's bottom is one frame).

Curves are smoothed robustly (a running-median outlier filter, then a 1-2-1 average); frames marked
unreliable (bridged poses) are interpolated over and never chosen as keyframes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from mftool.errors import InputError
from mftool.functions import FUNCTIONS
from mftool.geometry import se3
from mftool.perception.hands import hand_distance

#: The tool at rest moves slower than this (m/s) at least; the noise floor can raise it.
STILL_MPS = 0.025
#: A rest lasts at least this long (s), within this height (m) of the tool's start and this tilt (deg) of
#: upright (or upside down).
REST_S = 0.5
REST_HEIGHT_M = 0.025
REST_TILT_DEG = 20.0
#: An episode is a use when the tool comes this close (m) to the target.
USE_M = 0.08
#: How near (m) the function's frames are to the closest approach of the episode.
NEAR_M = 0.015
CONTACT_M = 0.006
#: The tool is clearly lifted this far (m) above its grasp height; the top of the lift tolerates dips this small.
LIFT_M = 0.03
TOP_TOL_M = 0.002
#: Pound: a strike's drop is at least this share of the fastest drop in the use, and its bottom within this
#: (m) of the tool's nearest approach to the target (see :func:`_first_strike`).
STRIKE_DROP_SHARE = 0.5
STRIKE_BAND_M = 0.03
#: The first approach to the target ends where the tool goes this far (m) from it (cut, brush): strokes
#: stay within 2 cm of a board, a knife carried back to be put down beside it goes 5-9 cm away.
APPROACH_M = 0.04
#: The stroke's height band (m) above the lowest height in contact (cut, brush).
STROKE_BAND_M = 0.01
#: The hand touches the tool within this (m), and its fingers take this long (s) to close from first touch;
#: the tool starts to move once they have (its minimum-jerk start is too gentle to time from motion alone).
HAND_CONTACT_M = 0.02
HAND_CLOSE_S = 0.2
HAND_PLATEAU_M = 0.01
#: A tool with a hand this near (m) is held, not resting (a dwell on the target is part of the use).
HELD_M = 0.03
#: Where a video shows hands, a use needs a hand within HOLD_M (m) of the tool from HOLD_LEAD_S (s) before the
#: tool moves until it rests: a tool that seems to move with no hand near is a tracking error, not a use.
HOLD_M = 0.10
HOLD_LEAD_S = 1.0
#: At most this many tool and target points enter the distance curves.
MAX_TOOL_POINTS = 400
MAX_TARGET_POINTS = 2000


@dataclass(frozen=True)
class Evidence:
    """Per-frame evidence (N,) for the function plan, in the target frame: ``t_s`` seconds, ``hand_tool_m`` the
    hand's nearest joint to the tool's points (NaN where no hand is known), ``tool_speed_mps`` the speed of the
    tool's centre, ``tool_target_m`` the nearest tool point to the target's points, ``tilt_deg`` the tilt of the
    tool's frame-0 vertical, and ``tool_height_m`` the height of the tool's centre along z."""

    t_s: np.ndarray
    hand_tool_m: np.ndarray
    tool_speed_mps: np.ndarray
    tool_target_m: np.ndarray
    tilt_deg: np.ndarray
    tool_height_m: np.ndarray


@dataclass(frozen=True)
class FunctionStep:
    """One step of the function plan: frame indices t_0 <= t_g < t_f < t_end and a confidence in [0, 1]."""

    function: str
    t_0: int
    t_g: int
    t_f: int
    t_end: int
    confidence: float


def _subsample(p: np.ndarray, n: int) -> np.ndarray:
    p = np.asarray(p, dtype=float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    return p if len(p) <= n else p[np.linspace(0, len(p) - 1, n).round().astype(int)]


def evidence_curves(
    t_s: np.ndarray,
    M: np.ndarray,
    tool_points0: np.ndarray,
    target_points: np.ndarray,
    hand_joints: Sequence[np.ndarray | None],
) -> Evidence:
    """The evidence curves of a demo: frame times ``t_s`` (N,), the tool's motion ``M`` (N, 4, 4) in the target
    frame (p_t = M_t p_0), its frame-0 points ``tool_points0`` (M, 3), the target's points (P, 3), and per frame
    the hand's 21 joints (21, 3) or None, all in the target frame."""
    t_s, M = np.asarray(t_s, dtype=float), np.asarray(M, dtype=float)
    n = len(t_s)
    if M.shape != (n, 4, 4) or len(hand_joints) != n:
        raise InputError(
            f"evidence: expected M ({n}, 4, 4) and {n} hand entries, got {M.shape}, {len(hand_joints)}"
        )
    tool, target = _subsample(tool_points0, MAX_TOOL_POINTS), _subsample(target_points, MAX_TARGET_POINTS)
    if len(tool) == 0 or len(target) == 0:
        raise InputError("evidence: the tool or the target has no points")
    c = se3.apply(M, tool.mean(axis=0))
    speed = np.linalg.norm(np.gradient(c, t_s, axis=0), axis=1) if n > 1 else np.zeros(n)
    up = M[:, :3, 2]  # the frame-0 vertical (0, 0, 1) turned by the motion
    tilt = np.degrees(np.arccos(np.clip(up[:, 2], -1.0, 1.0)))
    tool_target, hand_tool = np.empty(n), np.full(n, np.nan)
    target_tree = cKDTree(target)
    for i in range(n):
        p = se3.apply(M[i], tool)
        tool_target[i] = target_tree.query(p)[0].min()
        j = hand_joints[i]
        if j is not None and np.all(np.isfinite(j)):
            hand_tool[i] = hand_distance(np.asarray(j, dtype=float).reshape(-1, 3), p)
    return Evidence(t_s, hand_tool, speed, tool_target, tilt, c[:, 2])


def filled(x: np.ndarray, reliable: np.ndarray | None = None) -> np.ndarray:
    """``x`` (N,) with its unreliable and NaN samples interpolated over from their neighbours (N,); all NaN
    stays NaN."""
    x = np.asarray(x, dtype=float).copy()
    if reliable is not None:
        x[~np.asarray(reliable, dtype=bool)] = np.nan
    ok = np.isfinite(x)
    if not ok.any():
        return x
    idx = np.arange(len(x))
    return np.interp(idx, idx[ok], x[ok])


def smooth(x: np.ndarray, reliable: np.ndarray | None = None, *, window: int = 5) -> np.ndarray:
    """A robust smoothing of ``x`` (N,): unreliable and NaN samples interpolated over, outliers beyond three
    scaled MADs of a running median of ``window`` replaced by it, then a 1-2-1 average. All NaN stays NaN."""
    x = filled(x, reliable)
    if not np.isfinite(x).any():
        return x
    h = window // 2
    pad = np.pad(x, h, mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(pad, window)
    med = np.median(win, axis=1)
    mad = 1.4826 * np.median(np.abs(win - med[:, None]), axis=1)
    x = np.where(np.abs(x - med) > 3 * np.maximum(mad, 1e-9), med, x)
    pad = np.pad(x, 1, mode="edge")
    return 0.25 * pad[:-2] + 0.5 * pad[1:-1] + 0.25 * pad[2:]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs (stop inclusive) of the True runs of ``mask``."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    d = np.flatnonzero(np.diff(m.astype(int)))
    return [(int(a), int(b) - 1) for a, b in zip(d[::2], d[1::2], strict=True)]


def _move_span(rate: np.ndarray, i_peak: int, lo: int, hi: int) -> tuple[float, float]:
    """Where a rest-to-rest move whose rate ``rate`` (N,) peaks at ``i_peak`` starts and ends, from where its
    rate crosses 10% of the peak on both sides within [lo, hi] (a minimum-jerk move crosses at 8.6% and 91.4%
    of its duration)."""
    thr = 0.1 * rate[i_peak]
    a = i_peak
    while a > lo and rate[a - 1] > thr:
        a -= 1
    b = i_peak
    while b < hi and rate[b + 1] > thr:
        b += 1
    half = (b - a + 1) / 0.828 / 2
    return (a + b) / 2 - half, (a + b) / 2 + half


def _move_onset(rate: np.ndarray, i_peak: int, lo: int) -> float:
    """Where a move whose rate ``rate`` (N,) peaks at ``i_peak`` starts, from its rising side alone: a
    minimum-jerk move's rate crosses 10% of its peak at 8.6% of its duration and peaks at 50%, so the onset
    lies 0.086 / 0.414 of the rise before the crossing, searched back to ``lo``. Unlike
    :func:`_move_span`, a move that blends into the next (a lift that runs on into the carry and the
    strikes, its rate never falling to 10%) does not push the onset early."""
    thr = 0.1 * rate[i_peak]
    a = i_peak
    while a > lo and rate[a - 1] > thr:
        a -= 1
    return a - (i_peak - a) * 0.086 / 0.414


@dataclass(frozen=True)
class _Curves:
    t: np.ndarray
    speed: np.ndarray
    d: np.ndarray
    tilt: np.ndarray
    h: np.ndarray
    hand: np.ndarray
    reliable: np.ndarray
    h_raw: np.ndarray  # the height and the tool-target distance, unsmoothed (a strike can last one frame)
    d_raw: np.ndarray


def _episodes(c: _Curves) -> list[tuple[int, int]]:
    """(t_g, t_end) of each stretch between two rests of the tool."""
    n = len(c.t)
    fps = 1.0 / max(float(np.median(np.diff(c.t))), 1e-6) if n > 1 else 1.0
    v_still = max(STILL_MPS, 2.0 * float(np.percentile(c.speed, 10)))
    still = c.speed < v_still
    upright = (c.tilt < REST_TILT_DEG) | (c.tilt > 180.0 - REST_TILT_DEG)
    held = c.hand < HELD_M  # NaN (no hand seen) compares False: then stillness and pose decide alone
    rest = still & upright & (np.abs(c.h - c.h[0]) < REST_HEIGHT_M) & ~held
    runs = [r for r in _runs(rest) if r[1] - r[0] + 1 >= REST_S * fps or r[0] == 0 or r[1] == n - 1]
    if not runs or runs[0][0] != 0:
        runs.insert(0, (0, 0))
    out = []
    for (_, a_end), (b_start, _) in zip(runs, [*runs[1:], (n - 1, n - 1)], strict=True):
        if b_start - a_end < 2:
            continue
        lo, hi = a_end, b_start
        i_peak = lo + int(np.argmax(c.speed[lo : hi + 1]))
        peak = c.speed[i_peak]
        if peak < 2 * v_still:
            continue
        # The first move: the first local maximum of the speed above a quarter of the peak.
        above = np.flatnonzero(c.speed[lo : hi + 1] > 0.25 * peak)
        j = lo + int(above[0])
        while j < hi and c.speed[j + 1] >= c.speed[j]:
            j += 1
        t_move = int(np.clip(round(_move_onset(c.speed, j, lo)), lo, hi - 1))
        # The hand closes on the tool before it moves: where its contact began, if a hand is known.
        hand = c.hand[: t_move + 1]
        t_g = t_move
        # Touching: within HAND_CONTACT_M of the tool's seen points, or (a grip on a part hidden at t_0, such
        # as a mug's handle turned away) on the plateau of the hand's closest approach.
        contact = min(HAND_CONTACT_M, float(np.nanmin(np.append(hand, np.inf))) + HAND_PLATEAU_M)
        if np.isfinite(hand[-1]) and hand[-1] < contact and hand[-1] < HOLD_M:
            off = np.flatnonzero(~(hand < contact))
            t_touch = int(off[-1]) + 1 if len(off) else 0
            t_g = min(t_move, t_touch + round(HAND_CLOSE_S * fps))
        out.append((t_g, hi))
    return out


def _reliable_near(i: int, c: _Curves, lo: int, hi: int) -> tuple[int, bool]:
    """``i``, or the nearest reliable frame within [lo, hi]; and whether ``i`` itself was reliable."""
    if c.reliable[i]:
        return i, True
    ok = np.flatnonzero(c.reliable[lo : hi + 1])
    if len(ok) == 0:
        return i, False
    return lo + int(ok[np.argmin(np.abs(lo + ok - i))]), False


def _first_strike(c: _Curves, t_g: int, s0: int, hi: int) -> int:
    """Pound's t_f in [s0, hi]: the first strike, the bottom of the first fast drop of the lifted tool onto
    the target. Put down again at its resting height, a tool whose handle lay beside the target comes nearer
    it than at any strike (a hammer's, 1-2 mm against 9-14 mm at the nail), and a tracker's jitter at rest
    can read as fast, so only the lifted tool's frames count.

    A strike is over within a frame or two of a 5 fps video (the head falls in about 0.1 s), so it is read
    off the unsmoothed height: a frame where the height stops falling (a local minimum), reached by a drop
    at least STRIKE_DROP_SHARE of the fastest in the use, within STRIKE_BAND_M of the nearest approach to
    the target (a pose tracked at speed is centimetres off: the sample hammer demo's first strike reads
    2.6 cm from the nail, its last 0.7 cm). The tracker loses a tool at speed, so a strike's fall is often
    bridged: a drop into a tracked frame is measured from the last tracked frame before it over one frame's
    time (the fastest the unseen fall may have been; spread over the bridge, the sample pound demo's first
    strike fell at 0.08 m/s, and a 3 cm jitter on the nail two frames later read as the strike), and a drop into a bridged frame does not
    count. Without such a frame: the first contact reached fast, on the smoothed curves."""
    lifted = c.h[s0 : hi + 1] > c.h[t_g] + LIFT_M
    d = np.where(lifted, c.d_raw[s0 : hi + 1], np.inf) if lifted.any() else c.d_raw[s0 : hi + 1]
    into = np.arange(s0, hi + 2)
    last = np.maximum.accumulate(np.where(c.reliable, np.arange(len(c.t)), -1))[into - 1]
    before = np.where(last >= 0, last, into - 1)
    fall = (c.h_raw[before] - c.h_raw[into]) / (c.t[into] - c.t[into - 1])
    drop = np.where(c.reliable[into], fall, 0.0).clip(0.0, None)
    bottom = drop[:-1] > STRIKE_DROP_SHARE * drop.max()
    bottom &= c.h_raw[s0 + 1 : hi + 2] >= c.h_raw[s0 : hi + 1]
    strikes = np.flatnonzero(bottom & (d <= d.min() + STRIKE_BAND_M) & c.reliable[s0 : hi + 1])
    if len(strikes):
        return s0 + int(strikes[0])
    d = np.where(lifted, c.d[s0 : hi + 1], np.inf) if lifted.any() else c.d[s0 : hi + 1]
    touch = s0 + np.flatnonzero(d <= d.min() + CONTACT_M)
    fast = 0.5 * c.speed[s0 : hi + 1].max()
    strikes = [i for i in touch if c.speed[max(i - 2, 0) : i + 1].max() > fast]
    return int(strikes[0] if strikes else touch[0])


def _t_f(function: str, c: _Curves, t_g: int, t_end: int) -> int:
    lo, hi = t_g + 1, max(t_g + 1, t_end - 1)
    if function == "pour":
        rate = np.abs(np.gradient(c.tilt, c.t))
        i_max = lo + int(np.argmax(c.tilt[lo : hi + 1]))
        first = lo + int(np.flatnonzero(c.tilt[lo : i_max + 1] >= c.tilt[i_max] - 5.0)[0])
        i_rate = lo + int(np.argmax(rate[lo : first + 1]))
        est = _move_span(rate, i_rate, lo, hi)[1]
        return int(np.clip(round(est), first - 4, i_max))
    # The search starts at the top of the lift after the grasp: from where the tool is clearly up (a tracked
    # pose's millimetre jitter ends a strict climb at once), up while it does not come down by TOP_TOL_M.
    up = np.flatnonzero(c.h[lo : hi + 1] > c.h[t_g] + LIFT_M)
    s0 = lo + int(up[0]) if len(up) else lo
    while s0 < hi and c.h[s0 + 1] >= c.h[s0] - TOP_TOL_M:
        s0 += 1
    d = c.d[s0 : hi + 1]
    if function == "pound":
        return _first_strike(c, t_g, s0, hi)
    near = np.flatnonzero(d <= d.min() + NEAR_M)
    near = near[: 1 + int(np.argmax(np.append(np.diff(near) > 1, True)))]  # the first approach only
    down = np.clip(-np.gradient(c.h, c.t), 0.0, None)  # the descent rate
    if function == "scoop":  # the dip: where the first descent into the target comes to a stop
        i = s0 + int(near[0])
        while i < hi and down[i] > 0.2 * down[s0 : hi + 1].max():
            i += 1
        return i
    # cut, brush: the first frame in contact with the target and down at the stroke's height (the lowest
    # height while in contact, within a centimetre: a tracked pose jitters by millimetres), before the tool
    # first leaves the target: a knife put down on the table beside the board touches it too, lower than any
    # stroke
    h = c.h[s0 : hi + 1]
    left = np.flatnonzero((np.arange(len(d)) > near[0]) & (d > d.min() + APPROACH_M))
    first_use = d[: left[0] if len(left) else len(d)]
    touch = np.flatnonzero(first_use <= first_use.min() + CONTACT_M)
    if c.d[t_g] <= d.min() + CONTACT_M:
        # It starts touching the target (an eraser on a board's ledge): the lowest point of the approach.
        first = s0 + int(near[np.flatnonzero(h[near] <= h[near].min() + 0.004)[0]])
    else:
        first = s0 + int(touch[h[touch] <= h[touch].min() + STROKE_BAND_M][0])
    back = max(s0, first - 20)
    i_rate = back + int(np.argmax(down[back : first + 1]))
    est = _move_span(down, i_rate, back, hi)[1] if down[i_rate] > 0 else first
    return int(np.clip(round(est), first - 3, first + 3))


def function_plan(
    evidence: Evidence, functions: Sequence[str], *, reliable: np.ndarray | None = None
) -> list[FunctionStep]:
    """The function plan of a demo from its ``evidence``: one step per use of the tool, in time order, given
    the task's ``functions`` (mftool.functions.FUNCTIONS names, in task order: one function names every use;
    several are matched to the uses in order). ``reliable`` (N,) bool, False on bridged frames. Raises
    InputError when no use of the tool is found."""
    functions = list(functions)
    bad = [f for f in functions if f not in FUNCTIONS]
    if not functions or bad:
        raise InputError(f"function plan: functions {bad or functions!r}: expected names from {FUNCTIONS}")
    n = len(evidence.t_s)
    ok = np.ones(n, dtype=bool) if reliable is None else np.asarray(reliable, dtype=bool)
    c = _Curves(
        np.asarray(evidence.t_s, dtype=float),
        np.maximum(smooth(evidence.tool_speed_mps, ok), 0.0),
        smooth(evidence.tool_target_m, ok),
        smooth(evidence.tilt_deg, ok),
        smooth(evidence.tool_height_m, ok),
        smooth(evidence.hand_tool_m, ok),
        ok,
        filled(evidence.tool_height_m, ok),
        filled(evidence.tool_target_m, ok),
    )
    episodes = [(g, e) for g, e in _episodes(c) if c.d[g : e + 1].min() < USE_M]
    seen = np.where(np.isfinite(evidence.hand_tool_m), evidence.hand_tool_m, np.inf)  # raw: no filled gaps
    if np.isfinite(seen).any():  # the video shows hands: a use is one the hand takes part in
        lead = round(HOLD_LEAD_S / max(float(np.median(np.diff(c.t))), 1e-6)) if n > 1 else 0
        episodes = [(g, e) for g, e in episodes if seen[max(g - lead, 0) : e + 1].min() < HOLD_M]
    if not episodes:
        raise InputError(
            "function plan: no use found in the evidence (the tool never moves to the target with the hand on it)"
        )
    if len(functions) > 1:
        episodes = episodes[: len(functions)]
    steps = []
    t_0 = 0
    for k, (t_g, t_end) in enumerate(episodes):
        function = functions[min(k, len(functions) - 1)]
        t_f = _t_f(function, c, t_g, t_end)
        conf = 1.0
        t_g, fine_g = _reliable_near(t_g, c, 0, t_f - 1)
        t_g = max(t_g, 1)  # frame 0 is the initial state I_0: the grasp comes after it
        t_f, fine_f = _reliable_near(int(np.clip(t_f, t_g + 1, t_end - 1)), c, t_g + 1, t_end - 1)
        conf *= (1.0 if fine_g else 0.7) * (1.0 if fine_f else 0.7)
        hand = c.hand[t_g]
        conf *= 0.8 if not np.isfinite(hand) else (1.0 if hand < 0.03 else 0.5)
        conf *= 1.0 if c.d[t_f] < 0.02 or function == "pour" else 0.6
        steps.append(
            FunctionStep(function, int(min(t_0, t_g - 1)), int(t_g), int(t_f), int(t_end), round(conf, 3))
        )
        t_0 = t_end  # the next use starts from the state this one left
    return steps


class EvidenceKeyframes:
    """The default "keyframes" backend: :func:`function_plan` from the evidence curves.

    A backend of this kind is called with ``evidence`` (:class:`Evidence`), ``functions`` and keywords
    ``reliable`` (N,) bool and ``video`` (the stage's video: ``frame(i)`` gives RGB-D frames), and returns the
    steps. A video-language model (VideoCLIP, as in the paper) fits here; put what it answered in
    ``self.answer`` (JSON-ready) and the stage records it on /extract/backend_answers.
    """

    answer = None

    def __call__(self, evidence: Evidence, functions: Sequence[str], *, reliable=None, **_: object):
        return function_plan(evidence, functions, reliable=reliable)

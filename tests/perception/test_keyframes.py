import numpy as np
import pytest

from mftool.errors import InputError
from mftool.geometry import se3, so3
from mftool.perception.keyframes import Evidence, evidence_curves, function_plan

FPS = 15.0


def _mj(n):
    t = np.linspace(0, 1, n)
    return t**3 * (10 - 15 * t + 6 * t**2)


def _demo(function, rng, *, t_g=30, start_on_target=False, tool_x=0.25, target_top=0.04):
    """A synthetic use: rest, a carry over the target, the function at t_f, a carry back. The tool's centre
    rests at ``tool_x``; the function brings its bottom to a height of 4 cm, the top of a target ``target_top``
    high (lower: it stops on a part of the target its points miss, a nail's head). Returns the inputs and the
    true (t_g, t_f)."""
    tool = rng.uniform([-0.05, -0.02, 0.0], [0.05, 0.02, 0.03], (300, 3)) + np.array([tool_x, 0.0, 0.0])
    target = rng.uniform([-0.06, -0.06, 0.0], [0.06, 0.06, target_top], (600, 3))
    if start_on_target:
        tool = tool - [0.25, 0, -0.04]
    poses = [np.eye(4)] * (t_g + 1)
    c0 = tool.mean(axis=0)

    def move(T_to, n):
        T_from = poses[-1]
        for s in _mj(n + 1)[1:]:
            poses.append(se3.interpolate(T_from, T_to, s))

    above = se3.make(np.eye(3), [0.0, 0.0, 0.1] - c0 * [1, 1, 0] + [0, 0, 0.0])
    move(above, 25)
    if function == "pour":
        R = so3.exp(np.array([0, np.radians(100), 0]))
        move(se3.make(R, above[:3, 3]) @ se3.make(np.eye(3), [0, 0, 0]), 15)
    else:
        low = above.copy()
        low[2, 3] = 0.04 - (c0[2] - 0.015) if not start_on_target else -0.004
        move(low, 8)
    t_f = len(poses) - 1
    for _ in range(10):
        poses.append(poses[-1])
    move(above, 10)  # lift off before carrying back, as a person does
    move(np.eye(4), 25)
    poses += [np.eye(4)] * 20
    M = np.array(poses)
    hands = [None] * len(M)
    for i in range(len(M)):
        if i >= t_g - 3:
            hands[i] = se3.apply(M[i], np.tile(tool[0] + [0, 0, 0.005], (21, 1)))
        else:
            hands[i] = np.tile(tool[0] + [0, 0, 0.2], (21, 1))
    return np.arange(len(M)) / FPS, M, tool, target, hands, t_g, t_f


@pytest.mark.parametrize("function", ["pour", "cut", "brush", "scoop", "pound"])
def test_keyframes_of_a_synthetic_use(function):
    t, M, tool, target, hands, t_g, t_f = _demo(function, np.random.default_rng(0))
    (step,) = function_plan(evidence_curves(t, M, tool, target, hands), [function])
    assert abs(step.t_g - t_g) <= 3 and abs(step.t_f - t_f) <= 3, (step, t_g, t_f)


def test_no_hand_falls_back_to_motion_onset():
    t, M, tool, target, _hands, t_g, t_f = _demo("cut", np.random.default_rng(1))
    ev = evidence_curves(t, M, tool, target, [None] * len(t))
    assert np.isnan(ev.hand_tool_m).all()
    (step,) = function_plan(ev, ["cut"])
    assert abs(step.t_g - t_g) <= 3 and abs(step.t_f - t_f) <= 3


def test_bridged_frames_are_never_keyframes_and_noise_is_tolerated():
    rng = np.random.default_rng(2)
    t, M, tool, target, hands, _t_g, t_f = _demo("pour", rng)
    M = M.copy()
    M[:, :3, 3] += rng.normal(0, 0.001, (len(M), 3))
    reliable = np.ones(len(t), dtype=bool)
    reliable[t_f - 1 : t_f + 2] = False
    (step,) = function_plan(evidence_curves(t, M, tool, target, hands), ["pour"], reliable=reliable)
    assert reliable[step.t_f] and abs(step.t_f - t_f) <= 3 and step.confidence < 1.0


def _put_down_beside(function: str, target_top: float, tool_x: float):
    """A tool resting at ``tool_x`` used on the target (``_demo``), then carried back and put down on the
    table 1.5 mm from the target, still in the hand (so the use runs to the end of the video): the evidence
    curves and the true t_f."""
    t, M, tool, target, hands, _t_g, t_f = _demo(
        function, np.random.default_rng(5), tool_x=tool_x, target_top=target_top
    )
    lifted = t_f + 10 + 10  # the hold at the function, then the lift back above the target
    put = se3.make(np.eye(3), [0.06 + 0.05 + 0.0015 - tool_x, 0.0, 0.0])
    back = [M[lifted]]
    for T_to, n in ((se3.make(np.eye(3), [0.0, 0.0, 0.1]) @ put, 20), (put, 15)):
        T_from = back[-1]
        back += [se3.interpolate(T_from, T_to, s) for s in _mj(n + 1)[1:]]
    M = np.concatenate([M[: lifted + 1], np.array(back[1:]), np.repeat(put[None], 20, axis=0)])
    held = hands[lifted]
    hands = [
        *hands[: lifted + 1],
        *(se3.apply(T, se3.apply(se3.inverse(M[lifted]), held)) for T in M[lifted + 1 :]),
    ]
    t = np.arange(len(M)) / FPS
    return evidence_curves(t, M, tool, target, hands), t_f


def test_pound_strikes_are_made_lifted_not_by_the_put_down_beside_the_target():
    """A hammer strikes a nail head 1 cm above the block's points; put down beside the block it comes nearer
    the block than at the strike, and the strike is still t_f."""
    ev, t_f = _put_down_beside("pound", 0.03, 0.06 + 0.05 + 0.0015)
    assert ev.tool_target_m[-1] < ev.tool_target_m[t_f] - 0.005
    (step,) = function_plan(ev, ["pound"])
    assert abs(step.t_f - t_f) <= 3, (step, t_f)


def test_a_cut_is_on_the_first_approach_not_the_put_down_beside_the_target():
    """A knife resting 14 cm from the board cuts down onto its top (4 cm up), then is put down on the table
    beside it, 1.5 mm away: in contact there too, and lower than the stroke (bench/extract_quality.py's
    chef's knife, seed 2: t_f read at the put-down, 65 frames late)."""
    ev, t_f = _put_down_beside("cut", 0.04, 0.25)
    assert ev.tool_target_m[-1] < 0.006 and ev.tool_height_m[-1] < ev.tool_height_m[t_f] - 0.02
    (step,) = function_plan(ev, ["cut"])
    assert abs(step.t_f - t_f) <= 3, (step, t_f)


def test_two_uses_give_two_steps():
    t, M, tool, target, hands, _t_g, t_f = _demo("pound", np.random.default_rng(3))
    n = len(t)
    steps = function_plan(
        evidence_curves(np.arange(2 * n) / FPS, np.concatenate([M, M]), tool, target, hands + hands),
        ["pound"],
    )
    assert [abs(s.t_f - f) <= 3 for s, f in zip(steps, (t_f, n + t_f), strict=True)] == [True, True]


def test_unknown_function_and_no_use_are_errors():
    t, M, tool, target, hands, *_ = _demo("cut", np.random.default_rng(4))
    ev = evidence_curves(t, M, tool, target, hands)
    with pytest.raises(InputError, match="functions"):
        function_plan(ev, ["stir"])
    still = evidence_curves(t, np.repeat(np.eye(4)[None], len(t), 0), tool, target, hands)
    with pytest.raises(InputError, match="no use"):
        function_plan(still, ["cut"])


def test_a_motion_without_the_hand_near_is_not_a_use():
    t, M, tool, target, hands, _, _ = _demo("cut", np.random.default_rng(5))
    far = [
        h + np.array([0.0, 0.0, 0.3]) for h in hands
    ]  # the video shows a hand, but never at the tool: a tracking error
    with pytest.raises(InputError, match="no use found"):
        function_plan(evidence_curves(t, M, tool, target, far), ["cut"])
    (step,) = function_plan(evidence_curves(t, M, tool, target, [None] * len(t)), ["cut"])  # no hands: motion
    assert step.t_0 == 0 < step.t_g


@pytest.mark.parametrize("function", ["cut", "brush"])
def test_a_tool_that_starts_resting_on_the_target(function):
    t, M, tool, target, hands, t_g, t_f = _demo(function, np.random.default_rng(6), start_on_target=True)
    (step,) = function_plan(evidence_curves(t, M, tool, target, hands), [function])
    assert abs(step.t_g - t_g) <= 3 and abs(step.t_f - t_f) <= 3, (step, t_g, t_f)


def _curves(h, d, hand, fps=5.0):
    """Evidence from per-frame curves: the tool's centre height ``h`` (N,) (m, tilt 0), its distance to the
    target ``d`` (N,) and the hand's ``hand`` (N,); the speed is the height's rate."""
    t = np.arange(len(h)) / fps
    speed = np.abs(np.gradient(h, t))
    return Evidence(
        t, np.asarray(hand, float), speed, np.asarray(d, float), np.zeros(len(h)), np.asarray(h, float)
    )


def _pound_at_5fps():
    """A hammer demo at 5 fps: the hand hovers within 3 cm of the tool from frame 7 and closes on it at 11,
    where a lift starts that runs on into the carry (its speed never falls to 10 % of its peak: no rest
    between the moves); three strikes, each one frame at the bottom (frames 28, 32, 36), the first read
    2.5 cm off the nail by the tracker, the others 0.5 cm; carried back, put down, let go."""
    rise = _mj(11)
    h = np.concatenate(
        [
            np.zeros(12),
            0.10 * rise[1:],  # 12-21: the lift and carry, blended into ...
            0.10 + 0.02 * _mj(6)[1:],  # 22-26: ... the wind-up to 12 cm
            [0.16, 0.03, 0.10, 0.14, 0.16, 0.03, 0.10, 0.14, 0.16, 0.03],  # 27-36: strikes at 28, 32, 36
            0.10 * (1.0 - _mj(9)[1:]),  # 37-44: carried back down
            np.zeros(15),
        ]
    )
    d = np.maximum(h - 0.03, 0.0) + 0.005
    d[:12] = d[-15:] = 0.2
    d[28] = 0.025
    hand = np.full(len(h), 0.2)
    hand[7:11] = 0.025
    hand[11:-13] = 0.005
    return h, d, hand


def test_a_lift_that_runs_on_into_the_carry_starts_where_its_speed_rises():
    # The onset of the first move is read from its rising side: read from a span that never ends (the speed
    # stays up through the carry) it fell back to the end of the rest, when the hand first came near.
    h, d, hand = _pound_at_5fps()
    (step,) = function_plan(_curves(h, d, hand), ["pound"])
    assert 10 <= step.t_g <= 12, step


def test_pound_t_f_is_the_first_strike_of_a_5_fps_video_though_it_reads_far():
    # Each strike's bottom is one frame: smoothed, they vanish; and the first reads 2.5 cm from the nail,
    # farther than the last by more than a contact's tolerance.
    h, d, hand = _pound_at_5fps()
    (step,) = function_plan(_curves(h, d, hand), ["pound"])
    assert step.t_f == 28, step
    d_far = d.copy()
    d_far[28] = 0.05  # 4.5 cm farther than the others: not a strike on the target
    (step,) = function_plan(_curves(h, d_far, hand), ["pound"])
    assert step.t_f == 32, step


def test_pound_t_f_is_a_first_strike_whose_fall_was_bridged():
    # The tracker lost the tool as it fell (frames 26-27 bridged): interpolated over, the fall spreads over
    # three frames at a third of its speed, and the later strikes' one-frame drops made it too slow to count.
    h, d, hand = _pound_at_5fps()
    reliable = np.ones(len(h), dtype=bool)
    reliable[26:28] = False
    (step,) = function_plan(_curves(h, d, hand), ["pound"], reliable=reliable)
    assert step.t_f == 28, step

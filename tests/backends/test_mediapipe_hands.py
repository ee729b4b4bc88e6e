"""The default hand backend on real and simulated imagery (skipped when the model files are not fetched)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from mftool import backends
from mftool.backends import mediapipe_hands
from mftool.backends.hand import Hand2D

ROOT = Path(__file__).resolve().parents[2]


def shared_dir() -> Path:
    """../shared beside the checkout (for a git worktree: beside the main checkout)."""
    git = ROOT / ".git"
    main = ROOT
    if git.is_file():  # a worktree: "gitdir: <main>/.git/worktrees/<name>"
        main = Path(git.read_text().split(":", 1)[1].strip()).parents[2]
    return main.parent / "shared"


REAL = shared_dir() / "data" / "hrt1_whiteboard_eraser" / "rgb"
# Frames, chosen by eye, where the arm reaches the board and the hand on the eraser is seen from its
# back (not blurred, not hidden by the body); MediaPipe's own legacy API finds a hand on each of them too.
REAL_FRAMES = (72, 78, 84, 90, 96, 102, 108, 114, 126, 186, 192, 198, 204, 210, 222)


def _models_or_skip() -> Path:
    folder = mediapipe_hands.models_dir() / "mediapipe"
    if not (folder / mediapipe_hands.PALM_MODEL).is_file():
        pytest.skip(f"MediaPipe Hands models not fetched into {folder} (scripts/fetch_models.sh)")
    return folder


@pytest.fixture(scope="module")
def detector():
    _models_or_skip()
    return backends.create("hand", "mediapipe", track=False)


def _rgb(path: Path) -> np.ndarray:
    return cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def test_outputs_follow_the_protocol(detector):
    rgb = np.zeros((240, 320, 3), np.uint8)
    assert detector(rgb) == []
    with pytest.raises(ValueError, match=r"\(H, W, 3\) uint8"):
        detector(rgb.astype(float))


def test_finds_the_hand_on_the_eraser_in_the_real_recording(detector):
    if not REAL.is_dir():
        pytest.skip(f"no shared recording at {REAL}")
    found = 0
    for i in REAL_FRAMES:
        rgb = _rgb(REAL / f"{i:06d}.jpg")
        hands = detector(rgb)
        if not hands:
            continue
        hand = hands[0]
        assert isinstance(hand, Hand2D) and hand.score > 0.5
        u, v = np.round(hand.pixels[0]).astype(int)
        # The wrist is on the person: within the arm's reach box, and not on the white board or wall.
        assert 240 <= u <= 380 and 120 <= v <= 280, (i, u, v)
        assert rgb[v - 1 : v + 2, u - 1 : u + 2].mean() < 170, (i, rgb[v, u])
        assert np.ptp(hand.pixels, axis=0).max() < 80  # a hand about 30 px across, not a body
        assert np.abs(hand.world).max() < 0.15
        found += 1
    assert found >= len(REAL_FRAMES) - 2


def test_real_recording_with_tracking_is_deterministic():
    _models_or_skip()
    if not REAL.is_dir():
        pytest.skip(f"no shared recording at {REAL}")
    frames = [_rgb(REAL / f"{i:06d}.jpg") for i in range(100, 106)]
    a, b = (backends.create("hand", "mediapipe", track=True) for _ in range(2))
    for rgb in frames:
        ha, hb = a(rgb), b(rgb)
        assert len(ha) == len(hb) and all(
            np.array_equal(x.pixels, y.pixels) for x, y in zip(ha, hb, strict=True)
        )
    a.reset()
    assert a._tracked == []


def test_letterbox_keeps_pixels_for_non_square_images(detector):
    if not REAL.is_dir():
        pytest.skip(f"no shared recording at {REAL}")
    rgb = _rgb(REAL / "000090.jpg")
    wide = np.zeros((480, 960, 3), np.uint8)
    wide[:, 160:800] = rgb  # the same frame, padded sideways: the hand must move by exactly 160 px
    (a,), (b,) = detector(rgb), detector(wide)
    assert np.median(np.linalg.norm(b.pixels - (a.pixels + np.array([160.0, 0.0])), axis=1)) < 3.0


@pytest.fixture(scope="module")
def cut_demo(tmp_path_factory):
    from mftool.sim.demo import DemoConfig, write_demo

    path = tmp_path_factory.mktemp("hands") / "cut.mcap"
    write_demo(
        path,
        DemoConfig(
            function="cut", tool="knife", target="cutting_board", fps=3.0, particles=0, second_hand=False
        ),
    )
    return path


def _sim_frames(path: Path) -> list[tuple[np.ndarray, str, np.ndarray]]:
    """(rgb, handedness, logged pixels (21, 2)) of each frame whose right hand is fully in view."""
    from mftool.log import convert
    from mftool.log.reader import LogReader

    with LogReader(path) as reader:
        truth = {m.log_time_ns: m.proto for m in reader.iter_messages("/hand/keypoints")}
        out = []
        for m in reader.iter_messages("/camera/color"):
            rgb = convert.decode_image(m.proto)
            kp = truth.get(m.log_time_ns)
            px = None if kp is None else np.array(kp.pixels).reshape(21, 2)
            if px is not None and np.all((px >= 0) & (px < rgb.shape[1::-1])):
                out.append((rgb, kp.handedness, px))
    return out


@pytest.mark.slow
def test_sim_hand_pixels_and_handedness(detector, cut_demo):
    frames = _sim_frames(cut_demo)
    errors, sides, mirrored = [], [], []
    for rgb, side, px in frames:
        assert side == "right"
        hands = [h for h in detector(rgb) if np.linalg.norm(h.pixels.mean(0) - px.mean(0)) < 30]
        if not hands:
            continue
        err = float(np.median(np.linalg.norm(hands[0].pixels - px, axis=1)))
        errors.append(err)
        # Within 8 px the pose is the right way round (the open hand reaching); a grasping fist is often found
        # turned round (10-25 px), and then its handedness is too: only the former must say "right".
        if err < 8:
            sides.append(hands[0].handedness)
            flipped = detector(np.ascontiguousarray(rgb[:, ::-1]))
            px_f = px * [-1, 1] + [rgb.shape[1] - 1, 0]
            near = [h for h in flipped if np.linalg.norm(h.pixels.mean(0) - px_f.mean(0)) < 30]
            mirrored += [h.handedness for h in near[:1]]
    assert len(errors) >= 0.6 * len(frames), (len(errors), len(frames))
    assert np.median(errors) < 15.0, errors
    assert len(sides) >= 3 and sides.count("right") >= 0.8 * len(sides), sides
    assert len(mirrored) >= 3 and mirrored.count("left") >= 0.8 * len(mirrored), mirrored

"""MediaPipe Hands (palm detector + hand landmark model, 0.10.14 "full" models) on CPU through ai-edge-litert.

The default hand backend (kind "hand", name "mediapipe"): offline, deterministic, no network. The two .tflite
files (Apache-2.0, from the mediapipe 0.10.14 wheel) are fetched at setup time by scripts/fetch_models.sh into
``$MFTOOL_MODELS/mediapipe/`` (default ``sys.prefix/share/mftool/models``); see docs/backends.md.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from mftool.backends import _palm
from mftool.backends.hand import Hand2D
from mftool.errors import ConfigError

PALM_MODEL = "palm_detection_full.tflite"
LANDMARK_MODEL = "hand_landmark_full.tflite"
LANDMARK_SIZE = 224


def models_dir() -> Path:
    """Where mftool's model files live: ``$MFTOOL_MODELS``, else ``sys.prefix/share/mftool/models``."""
    env = os.environ.get("MFTOOL_MODELS")
    return Path(env) if env else Path(sys.prefix) / "share" / "mftool" / "models"


def _interpreter(path: Path, num_threads: int):
    try:
        from ai_edge_litert.interpreter import Interpreter
    except ImportError as e:  # pragma: no cover - a dependency of mftool; missing only in a broken venv
        raise ConfigError(
            f"the mediapipe hand backend needs ai-edge-litert ({e}); run ./scripts/bootstrap.sh"
        ) from e
    with (
        _quiet_stderr()
    ):  # the TFLite runtime prints "INFO: Created TensorFlow Lite XNNPACK delegate" to fd 2
        it = Interpreter(model_path=str(path), num_threads=num_threads)
        it.allocate_tensors()
    return it


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence file descriptor 2 (native code's stderr) for the duration."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _run(it, x: np.ndarray) -> list[np.ndarray]:
    it.set_tensor(it.get_input_details()[0]["index"], x[None].astype(np.float32))
    it.invoke()
    return [it.get_tensor(d["index"])[0] for d in it.get_output_details()]


def _box(pixels: np.ndarray) -> np.ndarray:
    return np.concatenate([pixels.min(0), pixels.max(0)])


class MediaPipeHands:
    """Finds up to ``max_hands`` hands in RGB images (see ``mftool.backends.hand``).

    With ``track`` (MediaPipe's video mode), a hand found in one frame gives the next frame's crop from its
    landmarks, so it is followed where the palm detector misses it; the palm detector still runs while fewer
    than ``max_hands`` hands are followed. Call ``reset()`` between videos. Without ``track`` every frame is
    independent (MediaPipe's static image mode).

    ``handedness`` is the person's own hand in the image as given (not mirrored): MediaPipe's model labels
    hands as if the image were a mirrored selfie, so its "Left" is reported here as "right".
    """

    def __init__(
        self,
        *,
        models: str | os.PathLike | None = None,
        max_hands: int = 2,
        min_detection: float = 0.5,
        min_presence: float = 0.5,
        track: bool = True,
        num_threads: int = 1,
    ) -> None:
        folder = Path(models) if models is not None else models_dir() / "mediapipe"
        missing = [f for f in (PALM_MODEL, LANDMARK_MODEL) if not (folder / f).is_file()]
        if missing:
            raise ConfigError(
                f"MediaPipe Hands model files missing in {folder}: {', '.join(missing)}; fetch them with "
                "./scripts/fetch_models.sh (run by ./scripts/bootstrap.sh), or set MFTOOL_MODELS to the folder "
                "holding mediapipe/"
            )
        self.folder = folder
        self._palm = _interpreter(folder / PALM_MODEL, num_threads)
        self._landmark = _interpreter(folder / LANDMARK_MODEL, num_threads)
        self._anchors = _palm.ssd_anchors()
        self.max_hands, self.min_detection, self.min_presence = max_hands, min_detection, min_presence
        self.track = track
        self._tracked: list[_palm.Rect] = []

    def reset(self) -> None:
        """Forget the hands followed from the previous frame."""
        self._tracked = []

    # --- the two models -------------------------------------------------------------------------------------

    def palms(self, rgb: np.ndarray) -> list[_palm.Rect]:
        """Hand crops from the palm detector on the letterboxed image, best first."""
        h, w = rgb.shape[:2]
        n = _palm.INPUT_SIZE
        s = n / max(h, w)
        pad = (n - s * np.array([w, h])) / 2
        # image pixel centres -> input pixel centres (both at integers)
        to_input = np.array([[s, 0, s * 0.5 + pad[0] - 0.5], [0, s, s * 0.5 + pad[1] - 0.5]])
        x = cv2.warpAffine(rgb, to_input, (n, n), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        boxes, scores = _run(self._palm, x.astype(np.float32) / 255.0)
        palms = _palm.detect(boxes, scores, self._anchors, min_score=self.min_detection)
        # detector-normalised [0, 1] -> image pixel centres
        from_input = np.array([[n / s, 0, -pad[0] / s - 0.5], [0, n / s, -pad[1] / s - 0.5]])
        return [_palm.rect_from_palm(p, from_input) for p in palms]

    def landmarks(self, rgb: np.ndarray, rect: _palm.Rect) -> Hand2D | None:
        """The hand in one crop, or None when the model says no hand is there."""
        n = LANDMARK_SIZE
        warp = cv2.invertAffineTransform(rect.affine(n, centres=True))
        crop = cv2.warpAffine(rgb, warp, (n, n), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        lm, presence, handed, world = _run(self._landmark, crop.astype(np.float32) / 255.0)
        presence = float(presence.reshape(-1)[0])
        if presence < self.min_presence:
            return None
        local = lm.reshape(21, 3)
        to_image = rect.affine(n, centres=False)
        pixels = local[:, :2] @ to_image[:, :2].T + to_image[:, 2]
        c, s = np.cos(rect.rotation), np.sin(rect.rotation)
        world = world.reshape(21, 3) @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
        # The model's handedness is P("Left") for a mirrored selfie, i.e. P(right hand) for an unmirrored one.
        side = "right" if float(handed.reshape(-1)[0]) >= 0.5 else "left"
        return Hand2D(pixels, world, presence, side)

    # --- one frame ------------------------------------------------------------------------------------------

    def __call__(self, rgb: np.ndarray) -> list[Hand2D]:
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(
                f"MediaPipeHands: expected an (H, W, 3) uint8 RGB image, found {rgb.shape} {rgb.dtype}"
            )
        rects = list(self._tracked) if self.track else []
        if len(rects) < self.max_hands:
            rects += self.palms(rgb)
        hands: list[Hand2D] = []
        for rect in rects:
            hand = self.landmarks(rgb, rect)
            if hand is None or any(_same(hand, other) for other in hands):
                continue
            hands.append(hand)
            if len(hands) == self.max_hands:
                break
        hands.sort(key=lambda hd: -hd.score)
        if self.track:
            self._tracked = [_palm.rect_from_landmarks(hd.pixels) for hd in hands]
        return hands


def _same(a: Hand2D, b: Hand2D, iou: float = 0.5) -> bool:
    """Whether two detections are one hand: their landmark boxes overlap by more than ``iou``."""
    ba, bb = _box(a.pixels), _box(b.pixels)
    lo, hi = np.maximum(ba[:2], bb[:2]), np.minimum(ba[2:], bb[2:])
    inter = np.prod(np.clip(hi - lo, 0, None))
    union = np.prod(ba[2:] - ba[:2]) + np.prod(bb[2:] - bb[:2]) - inter
    return bool(inter > iou * max(union, 1e-9))

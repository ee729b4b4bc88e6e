"""MediaPipe's palm detector, the part outside the .tflite: SSD anchors, box decoding, weighted NMS, and the
hand regions of interest (rotated rectangles) derived from palm detections and from landmarks.

Numbers are those of MediaPipe 0.10.14's palm_detection_full and hand_landmark graphs. Boxes and keypoints of
the detector are normalised to its 192 x 192 input; rectangles are in image pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

INPUT_SIZE = 192
# SsdAnchorsCalculator options of palm_detection_full: four layers, the last three sharing stride 16.
STRIDES = (8, 16, 16, 16)
ANCHOR_OFFSET = 0.5
NUM_KEYPOINTS = 7  # wrist centre, index MCP, middle MCP, ring MCP, pinky MCP, thumb CMC, thumb MCP
WRIST, MIDDLE_MCP = 0, 2


def ssd_anchors(input_size: int = INPUT_SIZE, strides: tuple[int, ...] = STRIDES) -> np.ndarray:
    """Anchor centres (N, 2) [x, y] normalised to the input, in the detector's output order.

    Layers of equal stride are merged into one grid with two anchors per layer (aspect ratio 1 and its
    interpolated scale; fixed_anchor_size makes both 1 x 1) at each cell, cells in row-major order:
    24 x 24 x 2 + 12 x 12 x 6 = 2016 for palm_detection_full."""
    out, layer = [], 0
    while layer < len(strides):
        last = layer
        while last < len(strides) and strides[last] == strides[layer]:
            last += 1
        per_cell = 2 * (last - layer)
        n = int(np.ceil(input_size / strides[layer]))
        ys, xs = np.meshgrid(
            (np.arange(n) + ANCHOR_OFFSET) / n, (np.arange(n) + ANCHOR_OFFSET) / n, indexing="ij"
        )
        cells = np.stack([xs.ravel(), ys.ravel()], axis=-1)
        out.append(np.repeat(cells, per_cell, axis=0))
        layer = last
    return np.concatenate(out)


@dataclass(frozen=True)
class Palm:
    """One palm detection, normalised to the detector's input: box [x_min, y_min, x_max, y_max], keypoints
    (7, 2) [x, y], score in [0, 1]."""

    box: np.ndarray
    keypoints: np.ndarray
    score: float


def decode_boxes(raw: np.ndarray, anchors: np.ndarray, input_size: int = INPUT_SIZE) -> np.ndarray:
    """Raw regressors (N, 18) -> (N, 18): box [x_min, y_min, x_max, y_max] then 7 keypoints [x, y], all
    normalised. Each raw value is an offset in input pixels from its anchor centre (x before y), w and h
    sizes in input pixels (TensorsToDetectionsCalculator with x/y/w/h_scale = 192, reverse_output_order)."""
    raw = np.asarray(raw, dtype=float) / input_size
    ax, ay = anchors[:, 0:1], anchors[:, 1:2]
    cx, cy = raw[:, 0:1] + ax, raw[:, 1:2] + ay
    w, h = raw[:, 2:3], raw[:, 3:4]
    kp = raw[:, 4 : 4 + 2 * NUM_KEYPOINTS].reshape(-1, NUM_KEYPOINTS, 2) + anchors[:, None, :]
    return np.concatenate(
        [cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2, kp.reshape(-1, 2 * NUM_KEYPOINTS)], 1
    )


def encode_boxes(decoded: np.ndarray, anchors: np.ndarray, input_size: int = INPUT_SIZE) -> np.ndarray:
    """The inverse of ``decode_boxes`` (for tests and synthetic detections)."""
    d = np.asarray(decoded, dtype=float)
    cx, cy = (d[:, 0] + d[:, 2]) / 2, (d[:, 1] + d[:, 3]) / 2
    w, h = d[:, 2] - d[:, 0], d[:, 3] - d[:, 1]
    kp = d[:, 4:].reshape(-1, NUM_KEYPOINTS, 2) - anchors[:, None, :]
    head = np.stack([cx - anchors[:, 0], cy - anchors[:, 1], w, h], axis=-1)
    return np.concatenate([head, kp.reshape(-1, 2 * NUM_KEYPOINTS)], 1) * input_size


def _iou(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    lo, hi = np.maximum(box[:2], boxes[:, :2]), np.minimum(box[2:4], boxes[:, 2:4])
    inter = np.prod(np.clip(hi - lo, 0, None), axis=1)
    area = np.prod(box[2:4] - box[:2])
    areas = np.prod(boxes[:, 2:4] - boxes[:, :2], axis=1)
    return inter / np.maximum(area + areas - inter, 1e-12)


def weighted_nms(decoded: np.ndarray, scores: np.ndarray, *, iou: float = 0.3) -> list[Palm]:
    """MediaPipe's WEIGHTED non-maximum suppression: take the best remaining detection, and replace its box
    and keypoints by the score-weighted mean of every remaining detection overlapping it by more than ``iou``
    (those are then dropped). Best first."""
    order = np.argsort(-scores, kind="stable")
    decoded, scores = decoded[order], scores[order]
    out = []
    while len(scores):
        overlap = _iou(decoded[0], decoded)
        group = overlap > iou
        group[0] = True
        w = scores[group]
        mean = (decoded[group] * w[:, None]).sum(0) / w.sum()
        out.append(Palm(mean[:4], mean[4:].reshape(NUM_KEYPOINTS, 2), float(scores[0])))
        decoded, scores = decoded[~group], scores[~group]
    return out


def detect(raw_boxes: np.ndarray, raw_scores: np.ndarray, anchors: np.ndarray, *, min_score: float = 0.5):
    """Palms from the detector's two outputs (N, 18) and (N,) or (N, 1) logits, best first."""
    logits = np.clip(np.asarray(raw_scores, dtype=float).reshape(-1), -100.0, 100.0)
    scores = 1.0 / (1.0 + np.exp(-logits))
    keep = scores >= min_score
    if not keep.any():
        return []
    return weighted_nms(decode_boxes(raw_boxes[keep], anchors[keep]), scores[keep])


# --- regions of interest ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Rect:
    """A rotated rectangle in image pixels: centre, size, and rotation in radians (positive turns the
    rectangle's up axis towards the image's +u, i.e. clockwise on screen)."""

    cx: float
    cy: float
    w: float
    h: float
    rotation: float

    def transform(self, *, scale: float, shift_y: float) -> Rect:
        """MediaPipe's RectTransformationCalculator with square_long: shift along the rectangle's own
        up axis by ``shift_y`` heights, make it square on its longer side, then scale it."""
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        cx = self.cx - self.h * shift_y * s
        cy = self.cy + self.h * shift_y * c
        side = max(self.w, self.h) * scale
        return Rect(float(cx), float(cy), float(side), float(side), self.rotation)

    def affine(self, size: int, *, centres: bool) -> np.ndarray:
        """(2, 3) map from a ``size`` x ``size`` crop to image pixels (crop up = rect up). Image pixels have
        their centres at integers; so do the crop's with ``centres`` (the map cv2.warpAffine wants), else the
        crop's coordinates run from 0 to ``size`` edge to edge (those of the landmark model's outputs)."""
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        A = np.array([[c * self.w, -s * self.h], [s * self.w, c * self.h]]) / size
        t = np.array([self.cx, self.cy]) - A @ np.full(2, size / 2 - (0.5 if centres else 0.0))
        return np.concatenate([A, t[:, None]], axis=1)


def _rotation(p0: np.ndarray, p1: np.ndarray) -> float:
    """Rotation that turns the direction p0 -> p1 (image pixels) to point up: 90 deg - atan2(-dy, dx)."""
    r = np.pi / 2 - np.arctan2(-(p1[1] - p0[1]), p1[0] - p0[0])
    return float((r + np.pi) % (2 * np.pi) - np.pi)


def rect_from_palm(palm: Palm, from_input: np.ndarray) -> Rect:
    """The hand's crop from a palm detection: ``from_input`` (2, 3) maps the detector's normalised input
    coordinates to image pixels (the letterbox); rotation from the wrist to the middle finger's MCP; shift
    half a box up, square, scale 2.6."""
    corners = np.array([[palm.box[0], palm.box[1]], [palm.box[2], palm.box[3]]])
    (x0, y0), (x1, y1) = corners @ from_input[:, :2].T + from_input[:, 2]
    kp = palm.keypoints @ from_input[:, :2].T + from_input[:, 2]
    rect = Rect((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0, _rotation(kp[WRIST], kp[MIDDLE_MCP]))
    return rect.transform(scale=2.6, shift_y=-0.5)


# Landmarks HandLandmarksToRectCalculator looks at: wrist, thumb CMC and MCP, and each finger's MCP and PIP.
_ROI_JOINTS = [0, 1, 2, 5, 6, 9, 10, 13, 14, 17, 18]


def rect_from_landmarks(pixels: np.ndarray) -> Rect:
    """The next frame's crop from this frame's 21 landmarks (video mode): rotation from the wrist towards
    the middle of the index, middle and ring PIP joints, the landmarks' bounding box in that rotated frame,
    shifted 0.1 up, square, scale 2.0."""
    px = np.asarray(pixels, dtype=float)
    target = ((px[6] + px[14]) / 2 + px[10]) / 2
    rot = _rotation(px[0], target)
    c, s = np.cos(rot), np.sin(rot)
    R = np.array([[c, -s], [s, c]])  # rect axes -> image axes
    local = px[_ROI_JOINTS] @ R  # image -> rect axes
    lo, hi = local.min(0), local.max(0)
    centre = R @ ((lo + hi) / 2)
    rect = Rect(float(centre[0]), float(centre[1]), float(hi[0] - lo[0]), float(hi[1] - lo[1]), rot)
    return rect.transform(scale=2.0, shift_y=-0.1)

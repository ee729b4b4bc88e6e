"""MediaPipe palm detector post-processing: anchors, box decoding, weighted NMS, hand crops."""

from __future__ import annotations

import numpy as np
import pytest

from mftool.backends import _palm


def test_anchor_count_and_layout():
    a = _palm.ssd_anchors()
    assert a.shape == (2016, 2)
    # stride 8: 24 x 24 cells, 2 anchors each, row-major (x fastest)
    np.testing.assert_allclose(a[0], a[1])
    np.testing.assert_allclose(a[0], [0.5 / 24, 0.5 / 24])
    np.testing.assert_allclose(a[2], [1.5 / 24, 0.5 / 24])
    np.testing.assert_allclose(a[2 * 24], [0.5 / 24, 1.5 / 24])
    np.testing.assert_allclose(a[1151], [23.5 / 24, 23.5 / 24])
    # three stride-16 layers merged: 12 x 12 cells, 6 anchors each
    np.testing.assert_allclose(a[1152:1158], np.tile([0.5 / 12, 0.5 / 12], (6, 1)))
    np.testing.assert_allclose(a[1158], [1.5 / 12, 0.5 / 12])
    np.testing.assert_allclose(a[-1], [11.5 / 12, 11.5 / 12])


def test_decoding_a_synthetic_anchor_and_its_round_trip():
    anchors = _palm.ssd_anchors()
    i = 1152 + 6 * (12 * 5 + 7)  # stride-16 cell (x 7, y 5)
    raw = np.zeros((1, 18))
    raw[0, :4] = [9.6, -19.2, 38.4, 57.6]  # dx, dy, w, h in input pixels
    raw[0, 4:6] = [-4.8, 9.6]  # first keypoint offset
    box = _palm.decode_boxes(raw, anchors[i : i + 1])[0]
    cx, cy = anchors[i]
    np.testing.assert_allclose(box[:4], [cx + 0.05 - 0.1, cy - 0.1 - 0.15, cx + 0.05 + 0.1, cy - 0.1 + 0.15])
    np.testing.assert_allclose(box[4:6], [cx - 0.025, cy + 0.05])
    np.testing.assert_allclose(box[6:], np.tile(anchors[i], 6))
    rng = np.random.default_rng(0)
    raws = rng.normal(0, 20, (2016, 18))
    raws[:, 2:4] = np.abs(raws[:, 2:4])
    np.testing.assert_allclose(
        _palm.encode_boxes(_palm.decode_boxes(raws, anchors), anchors), raws, atol=1e-9
    )


def test_weighted_nms_averages_overlapping_boxes_by_score():
    def det(x0, y0, s):
        return np.r_[[x0, y0, x0 + 0.2, y0 + 0.2], np.tile([x0 + 0.1, y0 + 0.1], 7)], s

    rows = [det(0.1, 0.1, 0.9), det(0.12, 0.1, 0.6), det(0.6, 0.6, 0.8)]
    palms = _palm.weighted_nms(np.array([r[0] for r in rows]), np.array([r[1] for r in rows]))
    assert [round(p.score, 2) for p in palms] == [0.9, 0.8]
    np.testing.assert_allclose(palms[0].box[0], (0.1 * 0.9 + 0.12 * 0.6) / 1.5)
    np.testing.assert_allclose(palms[1].box, [0.6, 0.6, 0.8, 0.8])
    assert palms[0].keypoints.shape == (7, 2)


def test_detect_thresholds_sigmoid_scores():
    anchors = _palm.ssd_anchors()
    logits = np.full(2016, -10.0)
    logits[100] = 3.0
    palms = _palm.detect(np.zeros((2016, 18)), logits[:, None], anchors)
    assert len(palms) == 1 and palms[0].score == pytest.approx(1 / (1 + np.exp(-3.0)))
    np.testing.assert_allclose(palms[0].box[:2], anchors[100])


@pytest.mark.parametrize(
    ("direction", "rotation_deg"), [((0, -1), 0), ((1, 0), 90), ((-1, 0), -90), ((0, 1), 180)]
)
def test_crop_rotation_turns_wrist_to_middle_finger_up(direction, rotation_deg):
    kp = np.zeros((7, 2))
    kp[0] = [0.5, 0.5]
    kp[2] = kp[0] + 0.05 * np.array(direction)
    palm = _palm.Palm(np.array([0.45, 0.45, 0.55, 0.55]), kp, 0.9)
    from_input = np.array([[400.0, 0, 0], [0, 400.0, 0]])  # normalised -> 400 px square image
    rect = _palm.rect_from_palm(palm, from_input)
    assert np.rad2deg(rect.rotation) % 360 == pytest.approx(rotation_deg % 360)
    assert rect.w == pytest.approx(40 * 2.6) and rect.h == rect.w
    # shifted half a box towards the fingers
    np.testing.assert_allclose([rect.cx, rect.cy], 200 + 20 * np.array(direction), atol=1e-9)
    # the crop's top centre lies towards the fingers
    A = rect.affine(224, centres=False)
    top = A[:, :2] @ [112, 0] + A[:, 2]
    np.testing.assert_allclose(top, [rect.cx, rect.cy] + rect.w / 2 * np.array(direction), atol=1e-9)


def test_rect_from_landmarks_covers_the_hand():
    rng = np.random.default_rng(1)
    px = rng.uniform(100, 160, (21, 2))
    px[0] = [130, 200]  # wrist below the fingers
    rect = _palm.rect_from_landmarks(px)
    A = np.linalg.inv(np.vstack([rect.affine(1, centres=False), [0, 0, 1]]))
    local = px @ A[:2, :2].T + A[:2, 2]
    assert np.all((local > 0) & (local < 1))

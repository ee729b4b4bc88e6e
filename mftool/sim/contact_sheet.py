"""`mftool sim sheet`: a contact sheet PNG of a log, to look at what a demo or scene contains.

Each column is one frame (the ground-truth keyframes t_0, t_g, t_f, t_end when the log has them, else
evenly spaced frames): on top the colour image with the first frame's masks tinted (tool orange, target
blue), hand keypoints as a skeleton, and the ground-truth functional keypoints (p_func red, p_grasp green,
p_center blue) where the log carries them; below it the depth, colourised (invalid pixels black).
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from mftool.errors import InputError
from mftool.geometry import pinhole, se3
from mftool.log import convert
from mftool.log.reader import LogReader

_BONES = [(0, 1), (1, 2), (2, 3), (3, 4)] + [
    (a, b)
    for f in range(4)
    for a, b in ((0, 5 + 4 * f), (5 + 4 * f, 6 + 4 * f), (6 + 4 * f, 7 + 4 * f), (7 + 4 * f, 8 + 4 * f))
]
_MASK_TINT = {"tool": (255, 140, 0), "target": (40, 120, 255)}
_KP_COLOURS = ((230, 30, 30), (30, 200, 60), (40, 90, 255))


def _frames(reader: LogReader, topic: str) -> list:
    return [m.proto for m in reader.iter_messages(topic)]


def _pick(n_frames: int, reader: LogReader, columns: int) -> list[tuple[int, str]]:
    """Frame indices to show, with labels: the GT keyframes if present, padded with evenly spaced frames."""
    chosen: dict[int, str] = {}
    if "/gt/function_plan" in reader.topics():
        for step in reader.read("/gt/function_plan")[0].proto.steps:
            for name in ("t_0", "t_g", "t_f", "t_end"):
                chosen.setdefault(min(getattr(step, name), n_frames - 1), name)
    for i in np.linspace(0, n_frames - 1, columns).round().astype(int):
        if len(chosen) >= columns:
            break
        chosen.setdefault(int(i), "")
    return sorted(chosen.items())


def _colourise(depth_mm: np.ndarray) -> np.ndarray:
    valid = depth_mm > 0
    if not valid.any():
        return np.zeros((*depth_mm.shape, 3), np.uint8)
    lo, hi = np.percentile(depth_mm[valid], [1, 99])
    scaled = np.clip((depth_mm.astype(np.float32) - lo) / max(hi - lo, 1.0) * 255, 0, 255).astype(np.uint8)
    rgb = cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO)[..., ::-1].copy()
    rgb[~valid] = 0
    return rgb


def _dot(img: np.ndarray, uv: np.ndarray, colour: tuple[int, int, int], r: int = 3) -> None:
    if np.all(np.isfinite(uv)):
        cv2.circle(img, (round(float(uv[0])), round(float(uv[1]))), r, colour, -1, lineType=cv2.LINE_AA)


def write_sheet(log: str | os.PathLike[str], out: str | os.PathLike[str], *, columns: int = 6) -> Path:
    """Draw the contact sheet of ``log`` into the PNG ``out`` (written atomically); returns its path."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise InputError(f"{out}: the contact sheet is a PNG; give a file name ending in .png")
    with LogReader(log) as reader:
        colours = _frames(reader, "/camera/color") if "/camera/color" in reader.topics() else []
        if not colours:
            raise InputError(f"{log}: no /camera/color frames to draw")
        depths = _frames(reader, "/camera/depth") if "/camera/depth" in reader.topics() else []
        K = convert.camera(reader.read("/camera/calibration")[0].proto)
        topics = reader.topics()
        masks = [m.proto for m in reader.iter_messages("/masks")] if "/masks" in topics else []
        hands: dict[int, list] = {}
        for m in reader.iter_messages("/hand/keypoints") if "/hand/keypoints" in topics else []:
            hands.setdefault(m.proto.frame_index, []).append(m.proto)
        gt_kp = (
            {m.proto.frame_index: m.proto for m in reader.iter_messages("/gt/keypoints")}
            if "/gt/keypoints" in topics
            else {}
        )
        T_cam_from_frame = np.eye(4)
        if "/camera/extrinsics" in topics:
            T_cam_from_frame = se3.inverse(
                convert.from_frame_transform(reader.read("/camera/extrinsics")[0].proto)
            )
        picks = _pick(len(colours), reader, columns)

    tiles = []
    for index, label in picks:
        rgb = convert.decode_image(colours[index]).copy()
        if index == 0:
            for m in masks:
                sel = np.frombuffer(m.mask, np.uint8).reshape(m.height, m.width).astype(bool)
                tint = np.array(_MASK_TINT.get(m.role, (255, 255, 255)), np.float32)
                rgb[sel] = (0.55 * rgb[sel] + 0.45 * tint).astype(np.uint8)
        for hk in hands.get(index, []):
            uv = np.array(hk.pixels, dtype=float).reshape(-1, 2)
            for a, b in _BONES:
                pa, pb = uv[a].round().astype(int), uv[b].round().astype(int)
                cv2.line(rgb, tuple(pa), tuple(pb), (255, 255, 0), 1, lineType=cv2.LINE_AA)
        if index in gt_kp:
            kp = gt_kp[index]
            pts = np.stack([convert.from_vec3(getattr(kp, k)) for k in ("p_func", "p_grasp", "p_center")])
            uv = pinhole.project(K, se3.apply(T_cam_from_frame, pts))
            for p, c in zip(uv, _KP_COLOURS, strict=True):
                _dot(rgb, p, c)
        text = f"{index}" + (f" {label}" if label else "")
        cv2.putText(rgb, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 2, cv2.LINE_AA)
        cv2.putText(rgb, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
        depth = _colourise(convert.decode_image(depths[index])) if index < len(depths) else np.zeros_like(rgb)
        tiles.append(np.vstack([rgb, depth]))
    sheet = np.hstack(tiles)
    ok, buf = cv2.imencode(".png", sheet[..., ::-1], [cv2.IMWRITE_PNG_COMPRESSION, 9])
    if not ok:
        raise InputError(f"{out}: could not encode the PNG")
    # Atomic: a temporary file beside the output (created with the usual umask permissions), then renamed.
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "xb") as f:
            f.write(buf.tobytes())
        os.replace(tmp, out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise InputError(f"{out}: cannot write ({exc.strerror})") from None
    return out

"""Pinhole intrinsics from the files RGB-D folders carry: Open3D's PinholeCameraIntrinsic JSON or fx/fy/cx/cy.

Two forms are read, as JSON, YAML or plain ``key value`` / ``key=value`` lines:

- Open3D: ``{"width": W, "height": H, "intrinsic_matrix": [9 numbers]}``, the matrix **column-major**
  (``[fx, 0, 0, 0, fy, 0, cx, cy, 1]``), as ``open3d.io.write_pinhole_camera_intrinsic`` writes it.
- Plain: ``fx``, ``fy``, ``cx``, ``cy`` in pixels; ``width``/``height`` are optional and come from the images.

Open3D's Azure Kinect recorder adds ``stream_length_usec``, the recording's length, which gives the frame rate
of a folder without time stamps (:func:`stream_length_s`).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import yaml

from mftool.errors import InputError

#: File names looked for in an RGB-D folder when no intrinsics file is given, in this order.
INTRINSICS_NAMES = ("intrinsic.json", "camera_intrinsic.json", "intrinsics.json")

_LINE = re.compile(r"^\s*([A-Za-z_]+)\s*[=:\s]\s*(\S+)\s*$")


def find_intrinsics(folder: Path) -> Path | None:
    """The first of INTRINSICS_NAMES that exists in ``folder``, or None."""
    for name in INTRINSICS_NAMES:
        if (folder / name).is_file():
            return folder / name
    return None


def _read_mapping(path: Path) -> dict:
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read intrinsics ({exc})") from None
    try:  # JSON first: Open3D indents its JSON with tabs, which YAML refuses
        data = json.loads(text)
    except ValueError:
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError:
            data = None
    if isinstance(data, dict):
        return data
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    matches = [_LINE.match(ln) for ln in lines]
    if not lines or not all(matches):
        raise InputError(
            f"{path}: intrinsics malformed; expected JSON/YAML or 'key value' lines with fx, fy, cx, cy"
        )
    return {m.group(1): m.group(2) for m in matches if m is not None}


def _number(path: Path, data: dict, key: str) -> float:
    if key not in data:
        raise InputError(f"{path}: intrinsics malformed: missing key {key!r}")
    try:
        value = float(data[key])
    except (TypeError, ValueError):
        raise InputError(
            f"{path}: intrinsics malformed: key {key!r} is not a number ({data[key]!r})"
        ) from None
    if not math.isfinite(value):
        raise InputError(f"{path}: intrinsics malformed: key {key!r} is not finite")
    return value


def _open3d_matrix(path: Path, data: dict) -> np.ndarray:
    values = data["intrinsic_matrix"]
    if not isinstance(values, list) or len(values) != 9:
        raise InputError(f"{path}: intrinsics malformed: key 'intrinsic_matrix' must be a list of 9 numbers")
    try:
        K = np.array([float(v) for v in values]).reshape(3, 3).T  # column-major -> K
    except (TypeError, ValueError):
        raise InputError(f"{path}: intrinsics malformed: key 'intrinsic_matrix' holds a non-number") from None
    if not np.allclose(K[2], [0.0, 0.0, 1.0]):
        raise InputError(
            f"{path}: intrinsics malformed: key 'intrinsic_matrix' is not a column-major pinhole matrix "
            f"(third row {K[2].tolist()}, expected [0, 0, 1]; a row-major matrix has cx, cy there)"
        )
    return K


def stream_length_s(path: Path) -> float | None:
    """The recording's length in seconds from the ``stream_length_usec`` that Open3D's Azure Kinect recorder
    writes into intrinsic.json, or None when the file has none."""
    data = _read_mapping(path)
    if "stream_length_usec" not in data:
        return None
    usec = _number(path, data, "stream_length_usec")
    if usec <= 0:
        raise InputError(f"{path}: intrinsics malformed: key 'stream_length_usec' must be positive")
    return usec / 1e6


def load_intrinsics(path: Path, image_size: tuple[int, int]) -> np.ndarray:
    """Read an intrinsics file; return K (3, 3) in pixels.

    ``image_size`` is the frames' (width, height); a ``width``/``height`` in the file must match it.
    """
    data = _read_mapping(path)
    width, height = image_size
    for key, actual in (("width", width), ("height", height)):
        if key in data and _number(path, data, key) != actual:
            raise InputError(f"{path}: intrinsics {key} {data[key]} differs from the frames' {actual}")
    if "intrinsic_matrix" in data:
        K = _open3d_matrix(path, data)
    else:
        fx, fy, cx, cy = (_number(path, data, k) for k in ("fx", "fy", "cx", "cy"))
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        key = "fx" if K[0, 0] <= 0 else "fy"
        raise InputError(f"{path}: intrinsics malformed: key {key!r} must be positive")
    return K

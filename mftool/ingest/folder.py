"""``mftool import folder``: an RGB-D image folder (colour jpg/png + 16-bit depth png) to a log.

Two layouts, found by themselves. A TUM RGB-D benchmark folder (``rgb.txt`` and ``depth.txt``; see
:mod:`mftool.ingest.tum`), or colour and depth images paired by file stem: a colour folder ``color/``,
``rgb/`` or ``image/`` beside ``depth/`` (what RGB-D recorders and Open3D's reconstruction tools write).
Intrinsics in ``intrinsic.json``, ``camera_intrinsic.json`` or ``intrinsics.json``; optional time stamps in
``timestamps.txt`` or ``timestamps.csv``.

Time stamps file: ``#`` lines are comments, and a first line whose last field is not a number is a CSV header.
Each other line is either ``STAMP`` (the lines follow the colour images in sorted order, one per image) or
``NAME,STAMP`` / ``NAME STAMP`` (NAME is the frame's file stem or file name). With unit ``auto``, stamps
written with a decimal point or exponent are seconds and a file of integers is nanoseconds. Stamps must
increase frame to frame. Without a file, the i-th colour image is at ``i / fps`` seconds (so a skipped frame
leaves a gap), fps being ``--fps``, else the frame count of the longer of the colour and depth streams over
the ``stream_length_usec`` of an Azure Kinect recorder's intrinsic.json, else 30 (which the summary says).
"Sorted" is numeric-aware: ``frame_9`` comes before ``frame_10``.

Relative paths in FolderConfig (and on the command line) are relative to the working folder, not to DIR.
"""

from __future__ import annotations

import hashlib
import itertools
import re
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage

from mftool.errors import ConfigError, InputError
from mftool.ingest import tum
from mftool.ingest.annotations import MaskSpec
from mftool.ingest.frames import (
    Frame,
    ImportSummary,
    Progress,
    Skipped,
    depth_image,
    no_progress,
    relative_name,
    write_frames,
)
from mftool.ingest.intrinsics import INTRINSICS_NAMES, find_intrinsics, load_intrinsics, stream_length_s
from mftool.log.channels import CAMERA
from mftool.log.convert import stamp
from mftool.log.reader import file_sha256
from mftool.log.writer import Provenance

COLOR_DIRS = ("color", "rgb", "image")
DEPTH_DIRS = ("depth",)
COLOR_SUFFIXES = (".jpg", ".jpeg", ".png")
PNG = b"\x89PNG\r\n\x1a\n"
TIMESTAMP_NAMES = ("timestamps.txt", "timestamps.csv")
TIMESTAMP_UNITS = ("auto", "s", "ns")
#: Depth png units per metre (mm) and frames per second when nothing else says.
DEFAULT_DEPTH_SCALE = 1000.0
DEFAULT_FPS = 30.0


@dataclass(frozen=True)
class FolderConfig:
    """Options of a folder import. Paths are as the user gives them (relative to the working folder).

    ``depth_scale`` is depth units per metre (None: the layout's own, 1000 = mm, or 5000 for TUM); ``fps``
    frames per second when there is no time stamps file (None: from the recorder's stream length, else an
    assumed DEFAULT_FPS, said in the summary); ``timestamp_unit`` is "auto", "s" or "ns".
    """

    color_dir: Path | None = None
    depth_dir: Path | None = None
    intrinsics: Path | None = None
    depth_scale: float | None = None
    fps: float | None = None
    timestamps: Path | None = None
    timestamp_unit: str = "auto"
    masks: tuple[MaskSpec, ...] = field(default_factory=tuple)
    task: str | None = None

    def __post_init__(self) -> None:
        if self.depth_scale is not None and not self.depth_scale > 0:
            raise ConfigError(
                f"--depth-scale must be positive (depth units per metre), got {self.depth_scale}"
            )
        if self.fps is not None and not self.fps > 0:
            raise ConfigError(f"--fps must be positive (frames per second), got {self.fps}")
        if self.timestamp_unit not in TIMESTAMP_UNITS:
            raise ConfigError(
                f"--timestamp-unit {self.timestamp_unit!r}: expected one of {', '.join(TIMESTAMP_UNITS)}"
            )


def _natural_key(name: str) -> list[int | str]:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]


def _find_dir(folder: Path, given: Path | None, names: tuple[str, ...], kind: str, flag: str) -> Path:
    if given is not None:
        if not given.is_dir():
            raise InputError(f"{given}: {kind} folder not found ({flag})")
        return given
    for name in names:
        if (folder / name).is_dir():
            return folder / name
    looked = ", ".join(f"{n}/" for n in names)
    raise InputError(f"{folder}: no {kind} folder found (looked for {looked}); give {flag} DIR")


def _list_images(directory: Path, suffixes: tuple[str, ...]) -> dict[str, Path]:
    found: dict[str, Path] = {}
    for path in sorted(directory.iterdir()):
        if not path.is_file() or path.suffix.lower() not in suffixes:
            continue
        if path.stem in found:
            raise InputError(
                f"{directory}: two images for frame {path.stem!r}: {found[path.stem].name}, {path.name}"
            )
        found[path.stem] = path
    return found


def _parse_stamp(token: str, unit: str, where: str) -> int:
    try:
        value = Decimal(token)
    except InvalidOperation:
        raise InputError(f"{where}: {token!r} is not a time stamp") from None
    if not value.is_finite() or value < 0 or (unit == "ns" and value != int(value)):
        raise InputError(f"{where}: {token!r} is not a time stamp in {unit}")
    return int(value * 10**9) if unit == "s" else int(value)


def read_timestamps(path: Path, unit: str, color_stems: list[str]) -> tuple[dict[str, int], str]:
    """Frame stem -> time stamp (integer nanoseconds) from a time stamps file, and the unit used ("s"/"ns")."""
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read time stamps ({exc})") from None
    rows: list[tuple[int, list[str]]] = []
    for number, line in enumerate(lines, 1):
        fields = [f for f in re.split(r"[,\s]+", line.strip()) if f]
        if fields and not line.lstrip().startswith("#"):
            rows.append((number, fields))
    if rows and not re.fullmatch(r"[-+0-9.eE]+", rows[0][1][-1]):
        rows = rows[1:]
    if any(len(f) > 2 for _, f in rows):
        number = next(n for n, f in rows if len(f) > 2)
        raise InputError(f"{path}:{number}: expected STAMP or NAME,STAMP")
    if unit == "auto":
        unit = "s" if any(re.search(r"[.eE]", f[-1]) for _, f in rows) else "ns"
    named = bool(rows) and len(rows[0][1]) == 2
    if any((len(f) == 2) != named for _, f in rows):
        raise InputError(f"{path}: mixes STAMP lines with NAME,STAMP lines")
    if named:
        stamps = {Path(f[0]).stem: _parse_stamp(f[1], unit, f"{path}:{n}") for n, f in rows}
    else:
        if len(rows) != len(color_stems):
            raise InputError(f"{path}: {len(rows)} time stamps for {len(color_stems)} colour images")
        stamps = {
            s: _parse_stamp(f[0], unit, f"{path}:{n}") for s, (n, f) in zip(color_stems, rows, strict=True)
        }
    return stamps, unit


def _decode(path: Path, data: bytes) -> np.ndarray:
    arr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if arr is None:
        raise InputError(f"{path}: unreadable image")
    return arr


@dataclass
class _FolderFrames:
    """The paired frames of a folder, read one at a time, with a digest of every byte read."""

    root: Path
    pairs: list[tuple[str, Path, Path, int]]
    depth_scale: float
    digest: Any = field(default_factory=hashlib.sha256)

    def _read(self, path: Path) -> bytes:
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise InputError(f"{path}: unreadable image ({exc.strerror})") from None
        self.digest.update(f"{relative_name(path, self.root)}\0{len(data)}\0".encode())
        self.digest.update(data)
        return data

    def __iter__(self) -> Iterator[Frame]:
        for stem, color_path, depth_path, t_ns in self.pairs:
            color_bytes = self._read(color_path)
            color = _decode(color_path, color_bytes)
            if color.dtype != np.uint8 or color.ndim != 3 or color.shape[2] not in (3, 4):
                raise InputError(
                    f"{color_path}: colour must be 8-bit RGB or RGBA, found {color.dtype} with shape {color.shape}"
                )
            depth = _decode(depth_path, self._read(depth_path))
            if depth.dtype != np.uint16 or depth.ndim != 2:
                channels = 1 if depth.ndim == 2 else depth.shape[2]
                raise InputError(
                    f"{depth_path}: depth is not 16-bit (found {depth.dtype}, {channels} channel(s)); "
                    "expected a single-channel 16-bit png"
                )
            fmt = (
                "jpeg"
                if color_bytes.startswith(b"\xff\xd8")
                else "png"
                if color_bytes.startswith(PNG)
                else ""
            )
            if not fmt:
                raise InputError(f"{color_path}: not a jpeg or png file (by its first bytes)")
            msg = CompressedImage(timestamp=stamp(t_ns), frame_id=CAMERA, format=fmt, data=color_bytes)
            h, w = color.shape[:2]
            yield Frame(stem, t_ns, msg, depth_image(depth, self.depth_scale, t_ns), (w, h))


def _frame_times(
    folder: Path, config: FolderConfig, color_stems: list[str], n_frames: int, intrinsics_path: Path
) -> tuple[dict[str, int], Path | None, str | None, float | None, str]:
    """The colour frames' stamps (ns), with the time stamps file and unit used (or None), the rate used (or
    None with a file), and where the times came from: the file, --fps, the recorder's stream length, or an
    assumed DEFAULT_FPS."""
    timestamps = config.timestamps or next(
        (folder / n for n in TIMESTAMP_NAMES if (folder / n).is_file()), None
    )
    if timestamps is not None:
        stamps, unit = read_timestamps(timestamps, config.timestamp_unit, color_stems)
        return stamps, timestamps, unit, None, f"{relative_name(timestamps, folder)} time stamps"
    if config.fps is not None:
        fps, origin = config.fps, f"--fps {config.fps:g}"
    elif (length_s := stream_length_s(intrinsics_path)) is not None:
        fps = n_frames / length_s
        origin = f"{relative_name(intrinsics_path, folder)} stream_length_usec: {n_frames} frames in {length_s:.3f} s"
    else:
        fps = DEFAULT_FPS
        origin = f"assumed {DEFAULT_FPS:g} fps: no time stamps file or stream length; give --fps"
    return {s: round(i * 1e9 / fps) for i, s in enumerate(color_stems)}, None, None, fps, origin


def _image_pairs(
    folder: Path, config: FolderConfig, intrinsics_path: Path
) -> tuple[list[tuple[str, Path, Path, int]], list[Skipped], dict[str, Any], dict[str, str]]:
    """A colour/depth folder's frames paired by file stem, the images left without a partner, the layout's
    parameters for the provenance (folders, time stamps file and unit, fps, where times came from) and the
    digest of the time stamps file by name (if any)."""
    color_dir = _find_dir(folder, config.color_dir, COLOR_DIRS, "colour", "--color-dir")
    depth_dir = _find_dir(folder, config.depth_dir, DEPTH_DIRS, "depth", "--depth-dir")
    colors = _list_images(color_dir, COLOR_SUFFIXES)
    depths = _list_images(depth_dir, (".png",))
    color_stems = sorted(colors, key=_natural_key)
    n_frames = max(len(colors), len(depths))
    stamps, timestamps, unit, fps, origin = _frame_times(
        folder, config, color_stems, n_frames, intrinsics_path
    )
    pairs, skipped = [], []
    for k, stem in enumerate(sorted(set(colors) | set(depths), key=_natural_key)):
        if stem not in depths:
            reason = f"no depth image of that name in {relative_name(depth_dir, folder)}/"
            skipped.append(Skipped(relative_name(colors[stem], folder), reason, k))
        elif stem not in colors:
            reason = f"no colour image of that name in {relative_name(color_dir, folder)}/"
            skipped.append(Skipped(relative_name(depths[stem], folder), reason, k))
        elif stem not in stamps:
            raise InputError(f"{timestamps}: no time stamp for frame {stem!r}")
        else:
            pairs.append((stem, colors[stem], depths[stem], stamps[stem]))
    for (prev, *_, t0), (stem, *_, t1) in itertools.pairwise(pairs):
        if t1 <= t0:
            raise InputError(f"{timestamps}: time stamp of frame {stem!r} is not after frame {prev!r}'s")
    params = {
        "layout": "folder",
        "color_dir": relative_name(color_dir, folder),
        "depth_dir": relative_name(depth_dir, folder),
        "timestamps": None if timestamps is None else relative_name(timestamps, folder),
        "timestamp_unit": unit,
        "fps": fps,
        "times_from": origin,
    }
    digests = {} if timestamps is None else {params["timestamps"]: file_sha256(timestamps)}
    return pairs, skipped, params, digests


def import_folder(
    folder: str | Path,
    output: str | Path,
    config: FolderConfig | None = None,
    *,
    progress: Progress = no_progress,
) -> ImportSummary:
    """Import the RGB-D folder ``folder`` into the log ``output``; see the module docstring for the layouts."""
    config = config or FolderConfig()
    folder, output = Path(folder), Path(output)
    if not folder.is_dir():
        raise InputError(f"{folder}: folder not found")
    intrinsics_path = config.intrinsics or find_intrinsics(folder)
    if intrinsics_path is None:
        raise InputError(
            f"{folder}: no intrinsics found (looked for {', '.join(INTRINSICS_NAMES)}); give --intrinsics FILE"
        )
    if not intrinsics_path.is_file():
        raise InputError(f"{intrinsics_path}: intrinsics file not found")
    inputs = {relative_name(intrinsics_path, folder): file_sha256(intrinsics_path)}
    if not (config.color_dir or config.depth_dir or config.timestamps) and tum.is_tum(folder):
        pairs, skipped = tum.tum_pairs(folder)
        layout = {"layout": "tum", "times_from": f"{tum.LISTS[0]} time stamps"}
        inputs |= {name: file_sha256(folder / name) for name in tum.LISTS}
        depth_scale = config.depth_scale or tum.DEPTH_SCALE
    else:
        pairs, skipped, layout, digests = _image_pairs(folder, config, intrinsics_path)
        inputs |= digests
        depth_scale = config.depth_scale or DEFAULT_DEPTH_SCALE
    if not pairs:
        raise InputError(f"{folder}: no frame has both a colour and a depth image; nothing to import")
    source = _FolderFrames(folder, pairs, depth_scale)
    for spec in config.masks:
        if spec.path.is_file():
            inputs[relative_name(spec.path, folder)] = file_sha256(spec.path)
    params = (
        asdict(config)
        | layout
        | {
            "intrinsics": relative_name(intrinsics_path, folder),
            "depth_scale": depth_scale,
            "masks": [f"{m.role}={relative_name(m.path, folder)}@{m.frame_index}" for m in config.masks],
        }
    )

    def provenance() -> Provenance:
        return Provenance(
            stage="import folder", params=params, inputs=inputs | {"frames": source.digest.hexdigest()}
        )

    def intrinsics(width: int, height: int) -> np.ndarray:
        return load_intrinsics(intrinsics_path, (width, height))

    keys = ("layout", "color_dir", "depth_dir", "intrinsics", "timestamps")
    return write_frames(
        output,
        provenance,
        source,
        len(pairs),
        intrinsics,
        masks=config.masks,
        task=config.task,
        skipped=skipped,
        source={k: params[k] for k in keys if k in params},
        rate_from=layout["times_from"],
        progress=progress,
    )

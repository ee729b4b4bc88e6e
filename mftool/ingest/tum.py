"""TUM RGB-D folders: ``rgb.txt`` and ``depth.txt`` list the images with their time stamps.

Each list holds ``STAMP PATH`` lines (stamp in seconds, path relative to the folder; ``#`` lines are
comments), as the TUM RGB-D benchmark publishes them. Depth pngs hold 5000 units per metre. A colour image is
paired with the depth image nearest to it in time within 20 ms (what the benchmark's ``associate.py`` does:
closest pairs first, each image used once); the log time is the colour stamp.
"""

from __future__ import annotations

import itertools
from decimal import Decimal, InvalidOperation
from pathlib import Path

from mftool.errors import InputError
from mftool.ingest.frames import Skipped, pair_by_stamp, relative_name

LISTS = ("rgb.txt", "depth.txt")
#: Depth png units per metre in the TUM RGB-D benchmark.
DEPTH_SCALE = 5000.0
#: The largest colour-depth stamp difference paired, as the benchmark's associate.py (0.02 s).
MAX_DIFFERENCE_MS = 20.0


def is_tum(folder: Path) -> bool:
    """Whether ``folder`` has the benchmark's rgb.txt and depth.txt."""
    return all((folder / name).is_file() for name in LISTS)


def read_list(path: Path) -> list[tuple[int, Path]]:
    """The (stamp in integer nanoseconds, image path) lines of an rgb.txt / depth.txt, in file order."""
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the image list ({exc})") from None
    rows = []
    for number, line in enumerate(lines, 1):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        if len(fields) != 2:
            raise InputError(f"{path}:{number}: expected 'STAMP PATH' (stamp in seconds)")
        try:
            seconds = Decimal(fields[0])
        except InvalidOperation:
            seconds = Decimal("NaN")
        if not seconds.is_finite() or seconds < 0:
            raise InputError(f"{path}:{number}: {fields[0]!r} is not a time stamp in seconds")
        image = path.parent / fields[1]
        if not image.is_file():
            raise InputError(f"{path}:{number}: image {fields[1]} not found")
        rows.append((int(seconds * 10**9), image))
    if not rows:
        raise InputError(f"{path}: no images listed")
    return rows


def tum_pairs(folder: Path) -> tuple[list[tuple[str, Path, Path, int]], list[Skipped]]:
    """The paired frames (name, colour path, depth path, colour stamp ns) in time order, and the images left
    without a partner."""
    colors, depths = (read_list(folder / name) for name in LISTS)
    for name, rows in zip(LISTS, (colors, depths), strict=True):
        for (t0, _), (t1, image) in itertools.pairwise(rows):
            if t1 <= t0:
                raise InputError(f"{folder / name}: time stamp of {image.name} is not after the line before")
    tolerance_ns = round(MAX_DIFFERENCE_MS * 1e6)
    pairs = pair_by_stamp([t for t, _ in colors], [t for t, _ in depths], tolerance_ns)
    paired_c, paired_d = {i for i, _ in pairs}, {j for _, j in pairs}
    why = f"no {{}} image within {MAX_DIFFERENCE_MS:g} ms in {{}}"
    skipped = [
        Skipped(relative_name(p, folder), why.format("depth", LISTS[1]), i)
        for i, (_, p) in enumerate(colors)
        if i not in paired_c
    ] + [
        Skipped(relative_name(p, folder), why.format("colour", LISTS[0]), j)
        for j, (_, p) in enumerate(depths)
        if j not in paired_d
    ]
    frames = [
        (relative_name(colors[i][1], folder), colors[i][1], depths[j][1], colors[i][0]) for i, j in pairs
    ]
    return frames, skipped

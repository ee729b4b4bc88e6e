"""TUM RGB-D benchmark folders: rgb.txt / depth.txt with time stamps, depth 5000 units per metre."""

from __future__ import annotations

from decimal import Decimal
from pathlib import Path

import cv2
import numpy as np
import pytest

from mftool.errors import InputError
from mftool.ingest import FolderConfig, import_folder
from mftool.log.convert import decode_image, depth_m
from mftool.log.reader import LogReader

T0 = 1305031102.175304  # a stamp of the benchmark's freiburg1_xyz sequence (s)


def _tum(root: Path, data, color_s: list[float], depth_s: list[float]) -> Path:
    """A TUM folder: colour pngs in rgb/, 16-bit depth pngs in depth/ (5000 per metre), both lists, intrinsics."""
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    rgb = ["# color images", "# file: 'rgbd_dataset_freiburg1_xyz.bag'", "# timestamp filename"]
    depth = ["# depth maps", "# file: 'rgbd_dataset_freiburg1_xyz.bag'", "# timestamp filename"]
    for i, t in enumerate(color_s):
        cv2.imwrite(str(root / "rgb" / f"{t:.6f}.png"), cv2.cvtColor(data.color_pixels(i), cv2.COLOR_RGB2BGR))
        rgb.append(f"{t:.6f} rgb/{t:.6f}.png")
    for i, t in enumerate(depth_s):
        cv2.imwrite(str(root / "depth" / f"{t:.6f}.png"), (data.depth_mm(i) * 5).astype(np.uint16))
        depth.append(f"{t:.6f} depth/{t:.6f}.png")
    (root / "rgb.txt").write_text("\n".join(rgb) + "\n")
    (root / "depth.txt").write_text("\n".join(depth) + "\n")
    (root / "intrinsics.txt").write_text(f"fx {data.FX}\nfy {data.FY}\ncx {data.CX}\ncy {data.CY}\n")
    return root


def test_tum_folder_pairs_nearest_depth_within_20_ms_at_the_colour_stamps(data, tmp_path):
    # colour at 30 fps; depth 7 ms late, one depth frame missing, one extra depth frame 100 ms after the end
    colors = [T0 + i / 30 for i in range(5)]
    depths = [t + 0.007 for k, t in enumerate(colors) if k != 2] + [colors[-1] + 0.1]
    root = _tum(tmp_path / "rgbd_dataset_freiburg1_xyz", data, colors, depths)

    summary = import_folder(root, tmp_path / "out.mcap", FolderConfig(intrinsics=root / "intrinsics.txt"))
    assert summary.frames == 4 and summary.source["layout"] == "tum"
    assert summary.rate_fps == pytest.approx(30.0, abs=1e-3) and summary.rate_from == "rgb.txt time stamps"
    assert [(s.frame, s.reason) for s in summary.skipped] == [
        (f"rgb/{colors[2]:.6f}.png", "no depth image within 20 ms in depth.txt"),
        (f"depth/{depths[-1]:.6f}.png", "no colour image within 20 ms in rgb.txt"),
    ]
    with LogReader(tmp_path / "out.mcap") as log:
        color = log.read("/camera/color")
        depth = log.read("/camera/depth")
        prov = log.provenance()
    assert [m.log_time_ns for m in color] == [int(Decimal(f"{colors[k]:.6f}") * 10**9) for k in (0, 1, 3, 4)]
    np.testing.assert_array_equal(decode_image(color[2].proto), data.color_pixels(3))
    # depth png units are 1/5000 m: stored as 32FC1 metres, equal to the mm the fixture started from
    assert depth[0].proto.encoding == "32FC1"
    np.testing.assert_allclose(depth_m(depth[2].proto), data.depth_mm(2) / 1000.0, rtol=1e-6)
    assert prov["params"]["depth_scale"] == 5000.0
    assert {"rgb.txt", "depth.txt", "intrinsics.txt"} <= set(prov["inputs"])


def test_tum_list_naming_a_missing_image_is_one_error(data, tmp_path):
    root = _tum(tmp_path / "tum", data, [T0], [T0])
    (root / "depth" / f"{T0:.6f}.png").unlink()

    with pytest.raises(InputError, match=r"depth.txt:4: image depth/.*\.png not found"):
        import_folder(root, tmp_path / "out.mcap", FolderConfig(intrinsics=root / "intrinsics.txt"))

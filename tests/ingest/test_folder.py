from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from mftool.errors import InputError
from mftool.ingest import FolderConfig, MaskSpec, import_folder
from mftool.ingest.frames import skipped_lines
from mftool.log.convert import decode_image, depth_m, intrinsics, stamp_ns
from mftool.log.reader import LogReader


def _read(path: Path) -> dict[str, list]:
    with LogReader(path) as log:
        out: dict[str, list] = {}
        for m in log.iter_messages():
            out.setdefault(m.topic, []).append(m)
        return out


def test_open3d_folder_keeps_colour_bytes_depth_mm_and_column_major_intrinsics(rgbd_folder, data, tmp_path):
    root = rgbd_folder(3, jpg=(1,))
    summary = import_folder(root, tmp_path / "out.mcap")
    assert (summary.frames, summary.width, summary.height, summary.skipped) == (3, data.W, data.H, [])
    msgs = _read(tmp_path / "out.mcap")
    (calib,) = msgs["/camera/calibration"]
    K = intrinsics(calib.proto)
    assert (K[0, 0], K[1, 1], K[0, 2], K[1, 2]) == (data.FX, data.FY, data.CX, data.CY)
    assert (calib.proto.width, calib.proto.height, calib.log_time_ns) == (data.W, data.H, 0)
    colors, depths = msgs["/camera/color"], msgs["/camera/depth"]
    assert [c.proto.format for c in colors] == ["png", "jpeg", "png"]
    for i, (c, d) in enumerate(zip(colors, depths, strict=True)):
        name = f"{i:06d}.{'jpg' if i == 1 else 'png'}"
        assert c.proto.data == (root / "color" / name).read_bytes()
        assert d.proto.encoding == "16UC1"
        np.testing.assert_array_equal(decode_image(d.proto), data.depth_mm(i))
        assert c.log_time_ns == d.log_time_ns == round(i * 1e9 / 30)
    np.testing.assert_array_equal(decode_image(colors[0].proto), data.color_pixels(0))


def test_missing_depth_is_reported_and_skipped_not_paired_with_a_neighbour(rgbd_folder, data, tmp_path):
    root = rgbd_folder(3, drop_depth=(1,))
    (root / "depth" / "000009.png").write_bytes((root / "depth" / "000002.png").read_bytes())
    summary = import_folder(root, tmp_path / "out.mcap")
    assert summary.frames == 2
    assert [s.frame for s in summary.skipped] == ["color/000001.png", "depth/000009.png"]
    assert str(summary.skipped[0]) == "color/000001.png: no depth image of that name in depth/; skipped"
    msgs = _read(tmp_path / "out.mcap")
    assert [c.proto.data for c in msgs["/camera/color"]] == [
        (root / "color" / f"{i:06d}.png").read_bytes() for i in (0, 2)
    ]
    np.testing.assert_array_equal(decode_image(msgs["/camera/depth"][1].proto), data.depth_mm(2))


@pytest.mark.parametrize("color_name", ["rgb", "image"])
def test_finds_rgb_and_image_layouts(rgbd_folder, tmp_path, color_name):
    root = rgbd_folder(2, color_name=color_name)
    assert import_folder(root, tmp_path / "out.mcap").source["color_dir"] == color_name


def test_explicit_dirs_and_plain_intrinsics_file(rgbd_folder, data, tmp_path):
    root = rgbd_folder(2)
    (root / "color").rename(root / "left")
    (root / "intrinsic.json").unlink()
    plain = tmp_path / "K.yaml"
    plain.write_text("fx: 60\nfy: 61\ncx: 4.0\ncy: 3.0\n")
    config = FolderConfig(color_dir=root / "left", intrinsics=plain)
    import_folder(root, tmp_path / "out.mcap", config)
    (calib,) = _read(tmp_path / "out.mcap")["/camera/calibration"]
    np.testing.assert_array_equal(intrinsics(calib.proto), [[60, 0, 4], [0, 61, 3], [0, 0, 1]])
    assert (calib.proto.width, calib.proto.height) == (data.W, data.H)


def test_depth_scale_other_than_mm_is_stored_as_metres(rgbd_folder, data, tmp_path):
    root = rgbd_folder(1)
    summary = import_folder(root, tmp_path / "out.mcap", FolderConfig(depth_scale=5000.0))
    assert summary.depth_encoding == "32FC1"
    (depth,) = _read(tmp_path / "out.mcap")["/camera/depth"]
    np.testing.assert_allclose(depth_m(depth.proto), data.depth_mm(0) / 5000.0, rtol=1e-6)
    assert depth_m(depth.proto)[0, 0] == 0.0


def test_timestamps_in_seconds_by_line_and_nanoseconds_by_name(rgbd_folder, tmp_path):
    root = rgbd_folder(3)
    (root / "timestamps.txt").write_text("# t\n1305031102.175304\n1305031102.211214\n1305031102.243256\n")
    import_folder(root, tmp_path / "a.mcap")
    times = [m.log_time_ns for m in _read(tmp_path / "a.mcap")["/camera/color"]]
    assert times == [1305031102175304000, 1305031102211214000, 1305031102243256000]
    stamps = tmp_path / "stamps.csv"
    stamps.write_text("frame,t_ns\n000002.png,900\n000000,100\n000001,500\n")
    import_folder(root, tmp_path / "b.mcap", FolderConfig(timestamps=stamps))
    msgs = _read(tmp_path / "b.mcap")["/camera/color"]
    assert [(m.log_time_ns, stamp_ns(m.proto.timestamp)) for m in msgs] == [
        (100, 100),
        (500, 500),
        (900, 900),
    ]


def test_timestamps_that_do_not_increase_or_do_not_count_up_are_refused(rgbd_folder, tmp_path):
    root = rgbd_folder(3)
    (root / "timestamps.txt").write_text("0.0\n0.2\n0.1\n")
    with pytest.raises(InputError, match=r"'000002'.*not after"):
        import_folder(root, tmp_path / "out.mcap")
    (root / "timestamps.txt").write_text("0.0\n0.2\n")
    with pytest.raises(InputError, match="2 time stamps for 3 colour images"):
        import_folder(root, tmp_path / "out.mcap")


def test_masks_by_role_and_frame_and_the_task(rgbd_folder, data, tmp_path):
    root = rgbd_folder(3)
    tool = np.zeros((data.H, data.W), dtype=bool)
    tool[1:3, 2:5] = True
    np.save(root / "tool.npy", tool)
    target = np.zeros((data.H, data.W), dtype=np.uint8)
    target[4:, :] = 255
    cv2.imwrite(str(tmp_path / "target.png"), target)
    masks = (
        MaskSpec.parse(f"tool={root / 'tool.npy'}"),
        MaskSpec.parse(f"target={tmp_path / 'target.png'}@2"),
    )
    task = "use the mug to pour into the bowl"
    import_folder(root, tmp_path / "out.mcap", FolderConfig(masks=masks, task=task))
    msgs = _read(tmp_path / "out.mcap")
    got = {m.proto.role: m for m in msgs["/masks"]}
    assert (got["tool"].proto.frame_index, got["target"].proto.frame_index) == (0, 2)
    assert got["target"].log_time_ns == msgs["/camera/color"][2].log_time_ns
    for role, expected in (("tool", tool), ("target", target)):
        p = got[role].proto
        assert (p.width, p.height) == (data.W, data.H)
        mask = np.frombuffer(p.mask, np.uint8).reshape(p.height, p.width)
        np.testing.assert_array_equal(mask, (expected != 0).astype(np.uint8))
    (t,) = msgs["/task"]
    assert (t.proto.text, t.proto.tool, t.proto.target, list(t.proto.functions)) == (
        task,
        "mug",
        "bowl",
        ["pour"],
    )


def test_mask_shape_that_differs_from_the_frames_is_refused_and_nothing_is_written(rgbd_folder, tmp_path):
    root = rgbd_folder(2)
    np.save(tmp_path / "small.npy", np.ones((3, 3), dtype=bool))
    config = FolderConfig(masks=(MaskSpec("tool", tmp_path / "small.npy"),))
    with pytest.raises(InputError, match=r"small.npy: mask shape 3x3 differs from the frames' 8x6"):
        import_folder(root, tmp_path / "out.mcap", config)
    assert not (tmp_path / "out.mcap").exists()


def test_same_folder_gives_identical_bytes_wherever_it_lies_and_is_left_as_it_was(rgbd_folder, tmp_path):
    root = rgbd_folder(3, jpg=(0,))
    np.save(root / "tool.npy", np.ones((6, 8), dtype=bool))
    config = FolderConfig(masks=(MaskSpec("tool", root / "tool.npy"),), task="pour")
    before = {p: p.read_bytes() for p in root.rglob("*") if p.is_file()}
    import_folder(root, tmp_path / "a.mcap", config)
    assert {p: p.read_bytes() for p in root.rglob("*") if p.is_file()} == before
    moved = shutil.copytree(root, tmp_path / "elsewhere" / "copy")
    import_folder(
        moved, tmp_path / "b.mcap", FolderConfig(masks=(MaskSpec("tool", moved / "tool.npy"),), task="pour")
    )
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    with LogReader(tmp_path / "a.mcap") as log:
        prov = log.provenance()
    assert prov["stage"] == "import folder"
    assert set(prov["inputs"]) == {"intrinsic.json", "tool.npy", "frames"}
    assert prov["params"]["masks"] == ["tool=tool.npy@0"] and prov["params"]["fps"] == 30.0


def test_frame_digest_changes_when_a_frame_file_changes(rgbd_folder, tmp_path):
    root = rgbd_folder(2)
    import_folder(root, tmp_path / "a.mcap")
    cv2.imwrite(str(root / "depth" / "000001.png"), np.full((6, 8), 7, np.uint16))
    import_folder(root, tmp_path / "b.mcap")
    digests = []
    for name in ("a.mcap", "b.mcap"):
        with LogReader(tmp_path / name) as log:
            digests.append(log.provenance()["inputs"]["frames"])
    assert digests[0] != digests[1]


def test_bad_folders_name_what_is_wrong(rgbd_folder, tmp_path):
    root = rgbd_folder(2)
    out = tmp_path / "out.mcap"
    (root / "color").rename(root / "colour")
    with pytest.raises(InputError, match=r"no colour folder found \(looked for color/, rgb/, image/\)"):
        import_folder(root, out)
    (root / "colour").rename(root / "color")
    cv2.imwrite(str(root / "depth" / "000001.png"), np.zeros((6, 8), np.uint8))
    with pytest.raises(InputError, match=r"000001.png: depth is not 16-bit"):
        import_folder(root, out)
    cv2.imwrite(str(root / "depth" / "000001.png"), np.zeros((5, 8), np.uint16))
    with pytest.raises(InputError, match=r"frame 000001: depth is 8x5, colour is 8x6"):
        import_folder(root, out)
    (root / "color" / "000001.png").write_bytes(b"not a png")
    with pytest.raises(InputError, match=r"000001.png: unreadable image"):
        import_folder(root, out)
    cv2.imwrite(str(root / "color" / "000001.bmp"), np.zeros((6, 8, 3), np.uint8))
    (root / "color" / "000001.bmp").rename(root / "color" / "000001.png")
    with pytest.raises(InputError, match=r"000001.png: not a jpeg or png file"):
        import_folder(root, out)
    (root / "intrinsic.json").write_text(json.dumps({"width": 8, "height": 6, "intrinsic_matrix": [1, 2]}))
    with pytest.raises(InputError, match=r"intrinsic.json: intrinsics malformed: key 'intrinsic_matrix'"):
        import_folder(root, out)
    assert not out.exists()
    with pytest.raises(InputError, match="nowhere: folder not found"):
        import_folder(tmp_path / "nowhere", out)


def test_azure_kinect_stream_length_gives_the_rate_from_the_longest_stream(rgbd_folder, tmp_path):
    root = rgbd_folder(4, drop_depth=(3,))  # colour has 4 frames, depth 3: the longest stream counts
    meta = json.loads((root / "intrinsic.json").read_text())
    meta |= {"color_mode": "MJPG_720P", "depth_mode": "NFOV_UNBINNED", "stream_length_usec": 266_667}
    (root / "intrinsic.json").write_text(json.dumps(meta))
    summary = import_folder(root, tmp_path / "out.mcap")
    assert summary.rate_fps == pytest.approx(15.0, abs=1e-3)
    assert summary.rate_from == "intrinsic.json stream_length_usec: 4 frames in 0.267 s"
    with LogReader(tmp_path / "out.mcap") as log:
        assert [m.log_time_ns for m in log.read("/camera/color")] == [
            round(i * 266_667_000 / 4) for i in range(3)
        ]
    over = import_folder(root, tmp_path / "fps.mcap", FolderConfig(fps=10.0))
    assert (over.rate_fps, over.rate_from) == (10.0, "--fps 10")


def test_without_time_stamps_or_stream_length_the_summary_says_the_rate_was_assumed(rgbd_folder, tmp_path):
    summary = import_folder(rgbd_folder(2), tmp_path / "out.mcap")
    assert summary.rate_fps == 30.0
    assert summary.rate_from == "assumed 30 fps: no time stamps file or stream length; give --fps"


def test_a_run_of_skipped_frames_is_one_line(rgbd_folder, tmp_path):
    root = rgbd_folder(8, drop_depth=(2, 3, 4, 5, 7))
    summary = import_folder(root, tmp_path / "out.mcap")
    assert skipped_lines(summary.skipped) == [
        "color/000002.png .. color/000005.png (4 frames): no depth image of that name in depth/; skipped",
        "color/000007.png: no depth image of that name in depth/; skipped",
    ]

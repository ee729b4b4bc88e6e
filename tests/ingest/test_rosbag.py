from __future__ import annotations

import numpy as np
import pytest

from mftool.errors import InputError
from mftool.ingest import MaskSpec, RosbagConfig, import_rosbag
from mftool.ingest.frames import pair_by_stamp
from mftool.log.convert import camera, decode_image, depth_m, intrinsics, stamp_ns
from mftool.log.reader import LogReader

T0 = 1_700_000_000_000_000_000  # a bag's stamps are wall-clock nanoseconds
DT = 33_333_333


def _read(path):
    with LogReader(path) as log:
        out: dict[str, list] = {}
        for m in log.iter_messages():
            out.setdefault(m.topic, []).append(m)
        return out, log.provenance()


def _camera(data, n=4, *, drop_depth=(), depth_offset_ns=3_000_000, color="rgb8"):
    """Colour, depth and info topics: depth lags colour by ``depth_offset_ns``; ``drop_depth`` frames missing."""
    convert = {
        "rgb8": lambda a: a,
        "bgr8": lambda a: a[..., ::-1],
        "rgba8": lambda a: np.dstack([a, a[..., :1]]),
    }
    colors = [data.image_msg(T0 + i * DT, convert[color](data.color_pixels(i)), color) for i in range(n)]
    depths = [
        data.image_msg(T0 + i * DT + depth_offset_ns, data.depth_mm(i), "16UC1")
        for i in range(n)
        if i not in drop_depth
    ]
    return {
        "/cam/color/image_raw": ("image", colors),
        "/cam/depth/image_raw": ("image", depths),
        "/cam/color/camera_info": ("info", [data.info_msg(T0)]),
    }


@pytest.mark.parametrize(
    ("storage", "color"),
    [("mcap", "rgb8"), ("mcap", "bgr8"), ("mcap", "rgba8"), ("sqlite3", "rgb8"), ("ros1", "bgr8")],
)
def test_picks_the_only_topics_and_pairs_by_stamp_across_a_dropped_depth_frame(
    write_bag, data, tmp_path, storage, color
):
    bag = write_bag(_camera(data, 4, drop_depth=(2,), color=color), storage=storage)
    summary = import_rosbag(bag, tmp_path / "out.mcap")
    assert summary.source == {
        "color_topic": "/cam/color/image_raw",
        "depth_topic": "/cam/depth/image_raw",
        "info_topic": "/cam/color/camera_info",
        "frame_ids": {"color": "cam", "depth": "cam", "info": "cam"},
    }
    assert summary.frames == 3 and summary.rate_fps == pytest.approx(1e9 / DT, rel=1e-6)
    assert [s.frame for s in summary.skipped] == [f"/cam/color/image_raw @ {(T0 + 2 * DT) / 1e9:.6f} s"]
    msgs, prov = _read(tmp_path / "out.mcap")
    colors, depths = msgs["/camera/color"], msgs["/camera/depth"]
    assert [c.log_time_ns for c in colors] == [T0 + i * DT for i in (0, 1, 3)]
    for k, i in enumerate((0, 1, 3)):
        np.testing.assert_array_equal(decode_image(colors[k].proto), data.color_pixels(i))
        np.testing.assert_array_equal(decode_image(depths[k].proto), data.depth_mm(i))
        assert depths[k].log_time_ns == colors[k].log_time_ns
        assert stamp_ns(depths[k].proto.timestamp) == T0 + i * DT + 3_000_000
    K = intrinsics(msgs["/camera/calibration"][0].proto)
    assert (K[0, 0], K[1, 1], K[0, 2], K[1, 2]) == (data.FX, data.FY, data.CX, data.CY)
    files = {
        "mcap": {"bag.mcap", "metadata.yaml"},
        "sqlite3": {"bag.db3", "metadata.yaml"},
        "ros1": {"bag.bag"},
    }
    assert prov["stage"] == "import rosbag" and set(prov["inputs"]) == files[storage]


def test_tolerance_decides_what_pairs(write_bag, data, tmp_path):
    bag = write_bag(_camera(data, 1, depth_offset_ns=25_000_000))
    with pytest.raises(
        InputError, match=r"no colour frame has a depth frame within 20 ms \(1 colour, 1 depth\)"
    ):
        import_rosbag(bag, tmp_path / "out.mcap")
    assert import_rosbag(bag, tmp_path / "out.mcap", RosbagConfig(sync_tolerance_ms=30)).frames == 1


def test_compressed_colour_keeps_the_bytes_and_32fc1_depth_stays_metres(write_bag, data, tmp_path):
    colors = [data.compressed_msg(T0 + i * DT, data.color_pixels(i)) for i in range(2)]
    metres = [data.depth_mm(i).astype(np.float32) / 1000 for i in range(2)]
    metres[1][1, 1] = np.nan
    depths = [data.image_msg(T0 + i * DT, metres[i], "32FC1") for i in range(2)]
    bag = write_bag(
        {"/c": ("compressed", colors), "/d": ("image", depths), "/info": ("info", [data.info_msg(T0)])}
    )
    import_rosbag(bag / "bag.mcap", tmp_path / "out.mcap")
    msgs, _ = _read(tmp_path / "out.mcap")
    assert [m.proto.data for m in msgs["/camera/color"]] == [c["data"] for c in colors]
    assert msgs["/camera/color"][0].proto.format == "png"
    got = depth_m(msgs["/camera/depth"][1].proto)
    assert msgs["/camera/depth"][1].proto.encoding == "32FC1" and got[1, 1] == 0.0
    np.testing.assert_allclose(np.delete(got.ravel(), 9), np.delete(metres[1].ravel(), 9))


def test_every_ambiguous_kind_is_listed_in_one_error_and_the_flags_pick(write_bag, data, tmp_path):
    topics = _camera(data, 2)
    topics["/cam/ir/image_raw"] = ("image", [data.image_msg(T0, data.color_pixels(5)[..., 0], "mono8")])
    depth_png = dict(data.compressed_msg(T0, data.color_pixels(0)), format="16UC1; compressedDepth")
    topics["/cam/depth/image_raw/compressedDepth"] = ("compressed", [depth_png])
    topics["/cam/aligned_depth/image_raw"] = ("image", [data.image_msg(T0, data.depth_mm(0), "16UC1")])
    topics["/cam/depth/camera_info"] = ("info", [data.info_msg(T0)])
    bag = write_bag(topics)
    with pytest.raises(InputError) as err:
        import_rosbag(bag, tmp_path / "out.mcap")
    assert str(err.value) == (
        f"{bag}: 2 colour image topics (/cam/color/image_raw, /cam/ir/image_raw); pick one with --color TOPIC; "
        "2 depth image (16UC1/32FC1) topics (/cam/aligned_depth/image_raw, /cam/depth/image_raw); pick one with "
        "--depth TOPIC; 2 CameraInfo topics (/cam/color/camera_info, /cam/depth/camera_info); pick one with "
        "--info TOPIC"
    )
    config = RosbagConfig(
        color="/cam/color/image_raw", depth="/cam/depth/image_raw", info="/cam/color/camera_info"
    )
    assert import_rosbag(bag, tmp_path / "out.mcap", config).frames == 2


#: The Azure Kinect ROS driver's colour CameraInfo: rational_polynomial with 8 coefficients.
KINECT_D = (0.5305, -2.6585, 0.00065, -0.00025, 1.4792, 0.4078, -2.4815, 1.4110)


@pytest.mark.parametrize("storage", ["mcap", "ros1"])
def test_distortion_model_coefficients_and_frame_ids_survive_the_import(write_bag, data, tmp_path, storage):
    topics = _camera(data, 2)
    topics["/cam/color/image_raw"][1][:] = [
        data.image_msg(T0 + i * DT, data.color_pixels(i), "rgb8", "rgb_camera_link") for i in range(2)
    ]
    topics["/cam/depth/image_raw"][1][:] = [
        data.image_msg(T0 + i * DT, data.depth_mm(i), "16UC1", "depth_camera_link") for i in range(2)
    ]
    info = data.info_msg(T0, "rational_polynomial", KINECT_D, "rgb_camera_link")
    topics["/cam/color/camera_info"] = ("info", [info])
    summary = import_rosbag(write_bag(topics, storage=storage), tmp_path / "out.mcap")
    ids = {"color": "rgb_camera_link", "depth": "depth_camera_link", "info": "rgb_camera_link"}
    msgs, prov = _read(tmp_path / "out.mcap")
    assert summary.source["frame_ids"] == prov["params"]["frame_ids"] == ids
    (cal,) = msgs["/camera/calibration"]
    assert (cal.proto.distortion_model, list(cal.proto.D)) == ("rational_polynomial", list(KINECT_D))
    cam = camera(cal.proto)
    assert cam.model == "rational_polynomial" and cam.distorted
    np.testing.assert_array_equal(cam.D, KINECT_D)


def test_a_distortion_model_mftool_cannot_apply_is_refused(write_bag, data, tmp_path):
    topics = _camera(data, 1)
    topics["/cam/color/camera_info"] = ("info", [data.info_msg(T0, "kannala_brandt", (0.1, 0.0, 0.0, 0.0))])
    with pytest.raises(
        InputError, match=r"\[/cam/color/camera_info\]: CameraInfo distortion model 'kannala_brandt'"
    ):
        import_rosbag(write_bag(topics), tmp_path / "out.mcap")


def test_bad_topic_name_and_bag_without_images(write_bag, data, tmp_path):
    bag = write_bag(_camera(data, 1))
    with pytest.raises(InputError, match=r"bad topic name '/nope' \(--depth\): not in the bag"):
        import_rosbag(bag, tmp_path / "out.mcap", RosbagConfig(depth="/nope"))
    with pytest.raises(
        InputError, match=r"'/cam/color/camera_info' \(--color\) is sensor_msgs/msg/CameraInfo"
    ):
        import_rosbag(bag, tmp_path / "out.mcap", RosbagConfig(color="/cam/color/camera_info"))
    only_info = write_bag({"/info": ("info", [data.info_msg(T0)])}, name="info_only")
    with pytest.raises(InputError, match="no image topics"):
        import_rosbag(only_info, tmp_path / "out.mcap")
    (tmp_path / "notes.txt").write_text("not a bag")
    with pytest.raises(InputError, match="not a ROS bag"):
        import_rosbag(tmp_path / "notes.txt", tmp_path / "out.mcap")
    with pytest.raises(InputError, match="bag not found"):
        import_rosbag(tmp_path / "missing", tmp_path / "out.mcap")
    assert not (tmp_path / "out.mcap").exists()


def test_masks_and_task_are_shared_with_the_folder_import(write_bag, data, tmp_path):
    bag = write_bag(_camera(data, 2))
    np.save(tmp_path / "m.npy", np.eye(data.H, data.W, dtype=np.int32) * 3)
    config = RosbagConfig(masks=(MaskSpec.parse(f"target={tmp_path / 'm.npy'}@1"),), task="pour water")
    import_rosbag(bag, tmp_path / "out.mcap", config)
    msgs, _ = _read(tmp_path / "out.mcap")
    (mask,) = msgs["/masks"]
    assert (mask.proto.role, mask.proto.frame_index, mask.log_time_ns) == ("target", 1, T0 + DT)
    assert mask.proto.mask == np.eye(data.H, data.W, dtype=np.uint8).tobytes()
    (task,) = msgs["/task"]
    assert (task.proto.text, task.proto.tool, list(task.proto.functions)) == ("pour water", "", [])


def test_pair_by_stamp_takes_the_closest_first_and_uses_each_depth_once():
    # depth 1 (t=12) is nearest to colour 1 (t=10) and colour 2 (t=13): colour 2 is closer and wins it.
    assert pair_by_stamp([0, 10, 13, 40], [1, 12, 41], 5) == [(0, 0), (2, 1), (3, 2)]
    assert pair_by_stamp([0, 10], [], 5) == []
    assert pair_by_stamp([20, 10], [11, 19], 0) == []
    assert pair_by_stamp([20, 10], [11, 19], 1) == [(1, 0), (0, 1)]


def test_a_topic_whose_definition_does_not_parse_does_not_stop_the_import(write_bag, data, tmp_path):
    """A service event topic (its schema the service's request --- response) beside the camera topics."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    bag = write_bag(_camera(data, 2))
    with_events = tmp_path / "events"
    with Reader(bag) as src, Writer(with_events, version=9, storage_plugin=StoragePlugin.MCAP) as dst:
        conns = {
            c.id: dst.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest)
            for c in src.connections
        }
        event = dst.add_connection(
            "/basic/_service_event",
            "test_msgs/srv/BasicTypes_Event",
            msgdef="bool a\n---\nbool b\n",
            rihs01="RIHS01_" + "0" * 64,
        )
        for conn, t, raw in src.messages():
            dst.write(conns[conn.id], t, raw)
        dst.write(event, T0, b"\x00\x01\x00\x00" + bytes(8))
    assert import_rosbag(with_events, tmp_path / "out.mcap").frames == 2


def test_a_lone_db3_file_imports(write_bag, data, tmp_path):
    bag = write_bag(_camera(data, 3), storage="sqlite3")
    summary = import_rosbag(bag / "bag.db3", tmp_path / "out.mcap")
    assert summary.frames == 3
    _, prov = _read(tmp_path / "out.mcap")
    assert set(prov["inputs"]) == {"bag.db3"}

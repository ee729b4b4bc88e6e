"""The import commands end to end, through `python -m mftool.cli.main` in a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from mftool.cli.main import main

DECODE_WITHOUT_MFTOOL = textwrap.dedent(
    """
    import json, sys
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
    out = {}
    with open(sys.argv[1], "rb") as f:
        for schema, channel, message, proto in make_reader(
            f, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            row = out.setdefault(channel.topic, {"schema": schema.name, "n": 0})
            row["n"] += 1
            if channel.topic == "/task":
                row["tool"], row["target"] = proto.tool, proto.target
            if channel.topic == "/camera/calibration":
                row["K"] = list(proto.K)
            if channel.topic == "/masks":
                row["role"], row["bytes"] = proto.role, len(proto.mask)
    assert "mftool" not in sys.modules
    print(json.dumps(out))
    """
)


@pytest.mark.slow
def test_folder_import_json_summary_and_a_log_plain_mcap_decodes(rgbd_folder, cli, data, tmp_path):
    root = rgbd_folder(3, drop_depth=(1,))
    np.save(tmp_path / "tool.npy", np.ones((data.H, data.W), dtype=bool))
    out = tmp_path / "demo.mcap"
    task = "use the spoon to scoop beans into the big bowl"
    r = cli(
        "import",
        "folder",
        root,
        "-o",
        out,
        "--json",
        "--mask",
        f"tool={tmp_path / 'tool.npy'}",
        "--task",
        task,
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert (summary["frames"], summary["width"], summary["height"]) == (2, data.W, data.H)
    assert summary["skipped"][0]["frame"] == "color/000001.png"
    assert (
        r.stderr.strip()
        == "mftool: warning: color/000001.png: no depth image of that name in depth/; skipped"
    )
    decoded = subprocess.run(
        [sys.executable, "-c", DECODE_WITHOUT_MFTOOL, str(out)], capture_output=True, text=True, check=True
    )
    topics = json.loads(decoded.stdout)
    assert topics["/camera/color"] == {"schema": "foxglove.CompressedImage", "n": 2}
    assert topics["/camera/depth"] == {"schema": "foxglove.RawImage", "n": 2}
    assert topics["/camera/calibration"]["K"] == [data.FX, 0, data.CX, 0, data.FY, data.CY, 0, 0, 1]
    assert (topics["/task"]["tool"], topics["/task"]["target"]) == ("spoon", "big bowl")
    assert (topics["/masks"]["role"], topics["/masks"]["bytes"]) == ("tool", data.W * data.H)


@pytest.mark.slow
def test_rosbag_import_prints_a_summary_line(write_bag, cli, data, tmp_path):
    t = 1_000_000_000
    bag = write_bag(
        {
            "/rgb": ("image", [data.image_msg(t, data.color_pixels(0), "rgb8")]),
            "/depth": ("image", [data.image_msg(t + 5_000_000, data.depth_mm(0), "16UC1")]),
            "/info": ("info", [data.info_msg(t)]),
        }
    )
    r = cli("import", "rosbag", bag, "-o", tmp_path / "out.mcap", "--sync-tolerance-ms", "10")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("wrote 1 frame (8x6, colour rgb8, depth 16UC1) to ")
    assert r.stdout.rstrip().endswith("; skipped 0; times from header stamps")


def _bad_inputs(root, tmp_path, bag):
    np.save(tmp_path / "small.npy", np.ones((2, 2), dtype=bool))
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    return {
        "missing folder": (["folder", tmp_path / "nope"], "nope: folder not found"),
        "no colour folder": (
            ["folder", root, "--color-dir", root / "x"],
            "colour folder not found (--color-dir)",
        ),
        "unknown role": (["folder", root, "--mask", "cup=a.npy"], "unknown role 'cup'"),
        "mask shape": (
            ["folder", root, "--mask", f"tool={tmp_path / 'small.npy'}"],
            "mask shape 2x2 differs",
        ),
        "bad topic": (["rosbag", bag, "--color", "/nope"], "bad topic name '/nope' (--color)"),
        "no bag": (["rosbag", tmp_path / "nobag"], "nobag: bag not found"),
        "not a bag": (["rosbag", root / "intrinsic.json"], "intrinsic.json: not a ROS bag"),
        "damaged bag": (["rosbag", junk], "junk.mcap: unreadable bag"),
        "wrong kind": (
            ["rosbag", bag, "--color", "/info"],
            "'/info' (--color) is sensor_msgs/msg/CameraInfo",
        ),
    }


@pytest.fixture
def bad_inputs(rgbd_folder, write_bag, data, tmp_path):
    root = rgbd_folder(1)
    bag = write_bag(
        {
            "/rgb": ("image", [data.image_msg(0, data.color_pixels(0), "rgb8")]),
            "/info": ("info", [data.info_msg(0)]),
        }
    )
    return _bad_inputs(root, tmp_path, bag)


def test_bad_inputs_give_one_error_line_and_exit_2(bad_inputs, capsys, tmp_path):
    for case, (args, expected) in bad_inputs.items():
        assert main(["import", *map(str, args), "-o", str(tmp_path / "out.mcap")]) == 2, case
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("mftool: error: "), (case, err)
        assert expected in err, (case, err)
    assert not (tmp_path / "out.mcap").exists()


@pytest.mark.slow
@pytest.mark.parametrize("case", ["missing folder", "mask shape", "bad topic"])
def test_bad_inputs_in_a_subprocess_print_no_traceback(bad_inputs, cli, tmp_path, case):
    args, expected = bad_inputs[case]
    r = cli("import", *args, "-o", tmp_path / "out.mcap")
    assert r.returncode != 0
    assert "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and expected in r.stderr, r.stderr


@pytest.mark.parametrize("storage", ["mcap", "sqlite3", "ros1"])
def test_log_commands_given_a_raw_bag_say_to_import_it(write_bag, data, capsys, tmp_path, storage):
    bag = write_bag({"/info": ("info", [data.info_msg(0)])}, storage=storage)
    lone = next(bag.glob("*.mcap"), None) if bag.is_dir() else None
    for path in [bag] if lone is None else [bag, lone]:
        for command in (
            ["info", str(path)],
            ["export", "json", str(path)],
            ["view", str(path), "-o", str(tmp_path / "x.rrd")],
        ):
            assert main(command) == 2, command
            err = capsys.readouterr().err
            assert err.startswith(f"mftool: error: {path}: is a ROS ") and err.count("\n") == 1, err
            assert f"not an mftool log; import it first: `mftool import rosbag {path} -o LOG.mcap`" in err


def test_a_run_of_skipped_frames_is_one_warning_and_the_summary_says_the_assumed_rate(
    rgbd_folder, capsys, tmp_path
):
    root = rgbd_folder(6, drop_depth=(1, 2, 3, 4))
    assert main(["import", "folder", str(root), "-o", str(tmp_path / "out.mcap")]) == 0
    out, err = capsys.readouterr()
    assert err == (
        "mftool: warning: color/000001.png .. color/000004.png (4 frames): no depth image of that name in depth/; "
        "skipped\n"
    )
    assert out.startswith("wrote 2 frames (8x6, colour png, depth 16UC1, 6 fps) to ")
    assert out.rstrip().endswith(
        "times from assumed 30 fps: no time stamps file or stream length; give --fps"
    )

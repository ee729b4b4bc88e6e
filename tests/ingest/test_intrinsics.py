from __future__ import annotations

import json

import numpy as np
import pytest

from mftool.errors import InputError
from mftool.ingest.intrinsics import find_intrinsics, load_intrinsics

K = [[600.0, 0.0, 320.0], [0.0, 610.0, 240.0], [0.0, 0.0, 1.0]]


def test_open3d_matrix_is_column_major(tmp_path):
    path = tmp_path / "camera_intrinsic.json"
    column_major = np.array(K).T.reshape(-1).tolist()
    path.write_text(json.dumps({"width": 640, "height": 480, "intrinsic_matrix": column_major}))
    assert find_intrinsics(tmp_path) == path
    np.testing.assert_array_equal(load_intrinsics(path, (640, 480)), K)


def test_the_file_open3d_writes_with_tabs(tmp_path):
    # open3d.io.write_pinhole_camera_intrinsic(path, PinholeCameraIntrinsic(640, 480, 600, 610, 320, 240))
    path = tmp_path / "intrinsic.json"
    path.write_text(
        '{\n\t"height" : 480,\n\t"intrinsic_matrix" : [ 600.0, 0.0, 0.0, 0.0, 610.0, 0.0, 320.0, 240.0, 1.0 ],'
        '\n\t"width" : 640\n}'
    )
    np.testing.assert_array_equal(load_intrinsics(path, (640, 480)), K)


def test_row_major_matrix_and_wrong_size_are_refused(tmp_path):
    path = tmp_path / "intrinsic.json"
    path.write_text(json.dumps({"width": 640, "height": 480, "intrinsic_matrix": np.ravel(K).tolist()}))
    with pytest.raises(InputError, match="key 'intrinsic_matrix' is not a column-major pinhole matrix"):
        load_intrinsics(path, (640, 480))
    path.write_text(
        json.dumps({"width": 640, "height": 480, "intrinsic_matrix": np.array(K).T.ravel().tolist()})
    )
    with pytest.raises(InputError, match="intrinsics width 640 differs from the frames' 320"):
        load_intrinsics(path, (320, 240))


@pytest.mark.parametrize(
    "text",
    [
        '{"fx": 600, "fy": 610, "cx": 320, "cy": 240}',
        "fx: 600\nfy: 610\ncx: 320\ncy: 240\n",
        "# from the driver\nfx 600\nfy 610\ncx=320\ncy 240\n",
    ],
)
def test_plain_fx_fy_cx_cy_in_json_yaml_or_text(tmp_path, text):
    path = tmp_path / "K.txt"
    path.write_text(text)
    np.testing.assert_array_equal(load_intrinsics(path, (640, 480)), K)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"fx": 600, "fy": 610, "cx": 320}', "missing key 'cy'"),
        ('{"fx": "wide", "fy": 610, "cx": 320, "cy": 240}', "key 'fx' is not a number"),
        ('{"fx": -1, "fy": 610, "cx": 320, "cy": 240}', "key 'fx' must be positive"),
        ("just some words here", "expected JSON/YAML or 'key value' lines"),
    ],
)
def test_malformed_files_name_the_key(tmp_path, text, message):
    path = tmp_path / "K.json"
    path.write_text(text)
    with pytest.raises(InputError, match=message):
        load_intrinsics(path, (640, 480))

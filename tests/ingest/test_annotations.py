from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from mftool.errors import InputError
from mftool.ingest.annotations import MaskSpec, load_mask, parse_task


@pytest.mark.parametrize(
    ("text", "tool", "function", "target"),
    [
        ("use the mug to pour into the bowl", "mug", "pour", "bowl"),
        ("Use a wooden spoon to scoop beans from the big pot.", "wooden spoon", "scoop", "big pot"),
        ("use the knife to cut the apple", "knife", "cut", "apple"),
    ],
)
def test_task_text_of_the_rule_gives_tool_function_and_target(text, tool, function, target):
    task = parse_task(text, 5)
    assert (task.text, task.tool, list(task.functions), task.target) == (text, tool, [function], target)
    assert task.timestamp.nanos == 5


@pytest.mark.parametrize("text", ["pour the water", "use the mug to pour", "use the mug to pour into", ""])
def test_task_text_off_the_rule_is_kept_with_empty_fields(text):
    task = parse_task(text, 0)
    assert (task.text, task.tool, task.target, list(task.functions)) == (text, "", "", [])


def test_mask_spec_parses_role_path_and_frame():
    assert MaskSpec.parse("tool=a/b.npy") == MaskSpec("tool", Path("a/b.npy"), 0)
    assert MaskSpec.parse("target=m@2x.png@12") == MaskSpec("target", Path("m@2x.png"), 12)
    assert MaskSpec.parse("target=me@home.png") == MaskSpec("target", Path("me@home.png"), 0)
    with pytest.raises(InputError, match="unknown role 'cup'; expected one of tool, target"):
        MaskSpec.parse("cup=a.npy")
    with pytest.raises(InputError, match="expected ROLE=PATH"):
        MaskSpec.parse("tool")


def test_load_mask_takes_bool_integers_and_png_and_refuses_floats(tmp_path):
    labels = np.array([[0, 3], [0, -1]], dtype=np.int16)
    np.save(tmp_path / "i.npy", labels)
    np.testing.assert_array_equal(load_mask(MaskSpec("tool", tmp_path / "i.npy")), [[0, 1], [0, 1]])
    cv2.imwrite(
        str(tmp_path / "m.png"), np.array([[0, 0, 0], [0, 0, 200]], dtype=np.uint8)[..., None].repeat(3, 2)
    )
    assert load_mask(MaskSpec("tool", tmp_path / "m.png")).tolist() == [[0, 0, 0], [0, 0, 1]]
    np.save(tmp_path / "f.npy", np.ones((2, 2)))
    with pytest.raises(InputError, match=r"f.npy: mask dtype float64; expected bool or integers"):
        load_mask(MaskSpec("tool", tmp_path / "f.npy"))
    np.save(tmp_path / "3d.npy", np.ones((2, 2, 2), dtype=bool))
    with pytest.raises(InputError, match=r"3d.npy: mask has shape \(2, 2, 2\)"):
        load_mask(MaskSpec("tool", tmp_path / "3d.npy"))

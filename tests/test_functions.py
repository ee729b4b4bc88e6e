import pytest

from mftool.functions import FUNCTIONS, canonical_function, functions_in_text


@pytest.mark.parametrize(
    "word, function",
    [
        ("wipe", "brush"),
        ("Wiping", "brush"),
        ("sweeps", "brush"),
        ("erase", "brush"),
        ("hit", "pound"),
        ("hitting", "pound"),
        ("hammered", "pound"),
        ("slice", "cut"),
        ("slicing", "cut"),
        ("ladle", "scoop"),
        ("pouring", "pour"),
        ("table", None),
        ("mug", None),
    ],
)
def test_everyday_words_name_functions(word, function):
    assert canonical_function(word) == function


def test_every_function_names_itself():
    assert [canonical_function(f) for f in FUNCTIONS] == list(FUNCTIONS)


def test_functions_in_text_keep_their_order():
    assert functions_in_text("wipe the whiteboard with the eraser") == ["brush"]
    assert functions_in_text("Hit the nail, then sweep the crumbs and pour the water") == [
        "pound",
        "brush",
        "pour",
    ]
    assert functions_in_text("put the cup on the shelf") == []

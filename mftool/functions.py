"""The five functions MimicFunc's benchmark covers, and the everyday words people use for them."""

from __future__ import annotations

import re

FUNCTIONS = ("pour", "cut", "scoop", "brush", "pound")

#: Everyday verbs (and their -s/-ing/-ed forms) for each function; no word that is also a common tool noun.
SYNONYMS: dict[str, tuple[str, ...]] = {
    "pour": ("pour", "decant", "empty"),
    "cut": ("cut", "slice", "chop", "carve", "dice"),
    "scoop": ("scoop", "ladle"),
    "brush": ("brush", "wipe", "sweep", "erase", "scrub", "dust", "mop", "polish"),
    "pound": ("pound", "hammer", "hit", "strike", "knock", "tap", "bang", "smash", "crush"),
}

_WORD = {w: f for f, words in SYNONYMS.items() for w in words}
_SUFFIX = re.compile(r"(?:s|es|ing|ed|d)$")


def canonical_function(word: str) -> str | None:
    """The function a single word names (``"Wiping"`` -> ``"brush"``), or None."""
    w = word.strip().lower()
    if w in _WORD:
        return _WORD[w]
    for stem in {_SUFFIX.sub("", w), re.sub(r"(\w)\1(?:ing|ed)$", r"\1", w), re.sub(r"ing$", "e", w)}:
        if stem in _WORD:
            return _WORD[stem]
    return None


def functions_in_text(text: str) -> list[str]:
    """The functions a task text names, in the order it names them (``"hit the nail, then wipe"``)."""
    out: list[str] = []
    for word in re.findall(r"[A-Za-z]+", text):
        f = canonical_function(word)
        if f is not None and (not out or out[-1] != f):
            out.append(f)
    return out

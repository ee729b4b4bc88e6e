"""What a user adds to imported frames by hand: object masks (``--mask ROLE=PATH[@FRAME]``) and the task text.

Task rule (no guessing): a text of the form ``use the <tool> to <function> ... the <target>`` gives
``tool`` (the words between "use the" and " to "), ``function`` (the first word after "to") and ``target``
(the words after the last "the"/"a"/"an" that follows the function, trailing punctuation dropped). The
articles "the", "a" and "an" are all accepted. Any other text is kept as it is, with the fields left empty.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from mftool.errors import InputError
from mftool.log._generated.object_mask_pb2 import ObjectMask
from mftool.log._generated.task_pb2 import Task
from mftool.log.convert import object_mask, stamp

ROLES = ("tool", "target")

_TASK = re.compile(
    r"^\s*use\s+(?:the|a|an)\s+(?P<tool>.+?)\s+to\s+(?P<function>[a-z][\w-]*)\b(?P<rest>.*)$", re.IGNORECASE
)
_ARTICLE = re.compile(r"\b(?:the|a|an)\s+", re.IGNORECASE)


@dataclass(frozen=True)
class MaskSpec:
    """One ``--mask``: the object role, the mask file (npy or png) and the frame index it belongs to."""

    role: str
    path: Path
    frame_index: int = 0

    @classmethod
    def parse(cls, text: str) -> MaskSpec:
        """Parse ``ROLE=PATH`` or ``ROLE=PATH@FRAME``."""
        role, sep, rest = text.partition("=")
        if not sep or not rest:
            raise InputError(f"--mask {text!r}: expected ROLE=PATH or ROLE=PATH@FRAME")
        if role not in ROLES:
            raise InputError(f"--mask {text!r}: unknown role {role!r}; expected one of {', '.join(ROLES)}")
        path, at, frame = rest.rpartition("@")
        if at and frame.isdigit():
            return cls(role, Path(path), int(frame))
        return cls(role, Path(rest), 0)


def load_mask(spec: MaskSpec) -> np.ndarray:
    """The mask as (H, W) uint8 with 0 = background, 1 = object (any nonzero value or channel is object)."""
    path = spec.path
    if not path.is_file():
        raise InputError(f"{path}: mask file not found")
    if path.suffix.lower() == ".npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise InputError(f"{path}: unreadable mask ({exc})") from None
        if arr.dtype != bool and not np.issubdtype(arr.dtype, np.integer):
            raise InputError(f"{path}: mask dtype {arr.dtype}; expected bool or integers (nonzero = object)")
    else:
        arr = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if arr is None:
            raise InputError(f"{path}: unreadable mask image")
        if arr.ndim == 3:
            arr = arr.any(axis=2)
    if arr.ndim != 2:
        raise InputError(f"{path}: mask has shape {arr.shape}; expected (height, width)")
    return (arr != 0).astype(np.uint8)


def mask_message(spec: MaskSpec, mask: np.ndarray, t_ns: int) -> ObjectMask:
    """An ObjectMask for a loaded (H, W) uint8 mask; ``source`` is the file name."""
    return object_mask(mask, spec.role, spec.frame_index, t_ns, spec.path.name)


def parse_task(text: str, t_ns: int) -> Task:
    """A Task from its text by the module's rule; fields stay empty when the text does not follow it."""
    task = Task(timestamp=stamp(t_ns), text=text)
    m = _TASK.match(text)
    if m is None:
        return task
    articles = list(_ARTICLE.finditer(m.group("rest")))
    if not articles:
        return task
    target = m.group("rest")[articles[-1].end() :].strip().rstrip(".!?,;:").strip()
    if not target:
        return task
    task.tool = m.group("tool").strip()
    task.target = target
    task.functions.append(m.group("function").lower())
    return task

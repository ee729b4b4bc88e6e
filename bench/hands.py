"""How often MediaPipe Hands finds the simulated hand in a demo log, over the frames where it is in view.

Runs in the MediaPipe venv (``bench/mediapipe_venv.sh``), never imports mftool: each LOG's frames and
/hand/keypoints are exported first by ``bench/hand_frames.py`` run with the mftool Python
(``--mftool-python``, else ``$MFTOOL_PYTHON``, else ``.venv/bin/python`` at the repository root), this tree on
its PYTHONPATH. Every frame goes through ``mp.solutions.hands.Hands(static_image_mode=True, max_num_hands=2,
min_detection_confidence=0.5)``. A logged hand is *in view* in a frame when all 21 of its /hand/keypoints
pixels lie inside the image (the keypoints carry the simulator's estimator-like noise, a few mm); it is
*found* when the centroid of a detection's 21 landmarks lies within ``--match-px`` pixels (default 60, scaled
by width / 1280) of the logged keypoints' centroid, and *found with its wrist* when that detection's wrist
also lies within ``--wrist-px`` (default 40, scaled alike) of the logged wrist (a fist seen from the knuckles
is often found with its pose turned round). MediaPipe's handedness label is not used (it assumes a mirrored
selfie image).

    .venv-mediapipe/bin/python bench/hands.py LOG [LOG ...] [--json] [--match-px 60] [--wrist-px 40]
        [--mftool-python PY]

From another script (e.g. ``bench/realism.py`` in the main venv), one log::

    out = subprocess.run(
        [mediapipe_python, "bench/hands.py", log, "--json", "--mftool-python", sys.executable],
        capture_output=True, text=True, check=True,
    )
    rate = json.loads(out.stdout)["overall"].get("right", {}).get("rate")  # None: never in view

``--json`` prints one object: ``{"logs": [per log], "functions": {function: counts}, "overall": counts}``;
per log ``{"log", "function", "tool", "width", "height", "frames", "hands": counts, "missed": {handedness:
[frame index, ...]}}``; ``counts`` is ``{handedness: {"in_view": int, "found": int, "rate": float | None,
"wrist_rate": float | None, "any_rate": float | None, "err_px": float | None}}``: ``rate`` = found /
in_view, ``wrist_rate`` the share found with its wrist, ``any_rate`` the share of in-view frames with any
detection, ``err_px`` the mean distance of a found hand's 21 landmarks to the logged pixels. A handedness
that is never logged in view is absent (``overall`` has no "right" key when no frame had the right hand).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import cv2
import mediapipe as mp
import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _mftool_python(arg: str | None) -> str:
    python = arg or os.environ.get("MFTOOL_PYTHON") or str(ROOT / ".venv" / "bin" / "python")
    if not Path(python).exists():
        sys.exit(f"hands.py: no mftool Python at {python}: pass --mftool-python or set MFTOOL_PYTHON")
    return python


def _export(log: str, out_dir: Path, python: str) -> dict:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
    }
    subprocess.run([python, str(ROOT / "bench" / "hand_frames.py"), log, str(out_dir)], check=True, env=env)
    return json.loads((out_dir / "frames.json").read_text())


def _detect(hands: mp.solutions.hands.Hands, image_path: Path) -> np.ndarray:
    """Landmark pixels (D, 21, 2) of the D hands MediaPipe finds in the image."""
    bgr = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
    h, w = bgr.shape[:2]
    result = hands.process(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    found = [[(p.x * w, p.y * h) for p in lm.landmark] for lm in result.multi_hand_landmarks or []]
    return np.array(found, dtype=float).reshape(-1, 21, 2)


def _counts(in_view: int, found: int, wrist: int, any_: int, err: list[float]) -> dict:
    return {
        "in_view": in_view,
        "found": found,
        "rate": found / in_view if in_view else None,
        "wrist_rate": wrist / in_view if in_view else None,
        "any_rate": any_ / in_view if in_view else None,
        "err_px": float(np.mean(err)) if err else None,
    }


def measure(log: str, python: str, match_px: float, wrist_px: float) -> tuple[dict, dict]:
    """Per-log result (see the module docstring) and its raw tallies
    {handedness: [in_view, found, found with wrist, any detection, errors]}."""
    tally: dict[str, list] = defaultdict(lambda: [0, 0, 0, 0, []])
    missed: dict[str, list[int]] = defaultdict(list)
    with tempfile.TemporaryDirectory(prefix="hands_") as tmp:
        doc = _export(log, Path(tmp), python)
        w, h = doc["width"], doc["height"]
        scale = w / 1280
        with mp.solutions.hands.Hands(
            static_image_mode=True, max_num_hands=2, min_detection_confidence=0.5
        ) as mph:
            for frame in doc["frames"]:
                logged = [
                    (hand["handedness"], np.array(hand["pixels"], dtype=float)) for hand in frame["hands"]
                ]
                logged = [(s, px) for s, px in logged if np.all((px >= 0) & (px < [w, h]))]
                if not logged:
                    continue
                dets = _detect(mph, Path(tmp) / frame["image"])
                for side, px in logged:
                    t = tally[side]
                    t[0] += 1
                    t[3] += len(dets) > 0
                    d = np.linalg.norm(dets.mean(axis=1) - px.mean(axis=0), axis=1)
                    if len(d) and d.min() <= match_px * scale:
                        best = dets[int(d.argmin())]
                        t[1] += 1
                        t[2] += np.linalg.norm(best[0] - px[0]) <= wrist_px * scale
                        t[4].append(float(np.linalg.norm(best - px, axis=1).mean()))
                    else:
                        missed[side].append(frame["index"])
    result = {
        "log": log,
        "function": doc["function"],
        "tool": doc["tool"],
        "width": w,
        "height": h,
        "frames": len(doc["frames"]),
        "hands": {side: _counts(*t) for side, t in sorted(tally.items())},
        "missed": dict(sorted(missed.items())),
    }
    return result, dict(tally)


def _sum(tallies: list[dict]) -> dict:
    total: dict[str, list] = defaultdict(lambda: [0, 0, 0, 0, []])
    for tally in tallies:
        for side, counts in tally.items():
            t = total[side]
            for k in range(4):
                t[k] += counts[k]
            t[4] += counts[4]
    return {side: _counts(*t) for side, t in sorted(total.items())}


def _fmt(c: dict) -> str:
    def pct(x: float | None) -> str:
        return "-" if x is None else f"{100 * x:5.1f} %"

    err = "-" if c["err_px"] is None else f"{c['err_px']:.1f}"
    return (
        f"{c['found']:4d}/{c['in_view']:<4d} {pct(c['rate']):>8}  wrist {pct(c['wrist_rate']):>8}  "
        f"any {pct(c['any_rate']):>8}  err {err:>5} px"
    )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("logs", nargs="+", metavar="LOG", help="sim demo logs (.mcap)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.add_argument(
        "--match-px", type=float, default=60.0, help="centroid radius at 1280 px (default 60)"
    )
    parser.add_argument("--wrist-px", type=float, default=40.0, help="wrist radius at 1280 px (default 40)")
    parser.add_argument(
        "--mftool-python", help="the Python that runs bench/hand_frames.py (has mftool's deps)"
    )
    args = parser.parse_args()
    python = _mftool_python(args.mftool_python)
    results, by_function = [], defaultdict(list)
    for log in args.logs:
        result, tally = measure(log, python, args.match_px, args.wrist_px)
        results.append(result)
        by_function[result["function"]].append(tally)
    functions = {f: _sum(t) for f, t in by_function.items()}
    overall = _sum([t for ts in by_function.values() for t in ts])
    if args.json:
        print(json.dumps({"logs": results, "functions": functions, "overall": overall}))
        return
    for r in results:
        for side, c in r["hands"].items():
            print(
                f"{Path(r['log']).name:32s} {r['function']:6s} {r['width']}x{r['height']} {side:5s} {_fmt(c)}"
            )
    for f, counts in functions.items():
        for side, c in counts.items():
            print(f"{'function ' + str(f):32s} {'':16s} {side:5s} {_fmt(c)}")
    for side, c in overall.items():
        print(f"{'overall':32s} {'':16s} {side:5s} {_fmt(c)}")


if __name__ == "__main__":
    main()

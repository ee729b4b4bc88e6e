"""Issue 8's quality table: `mftool extract` against the simulator's ground truth, per function.

For each function, each of its tools (``--tools-per-function`` of the five, in `mftool sim tools` order) and each
layout seed, a `mftool sim demo` (15 fps, ``--size``, sensor depth noise, no particles) is extracted twice: with
the demo's /hand/keypoints, and with them removed (the default hand backend, MediaPipe, runs). Each extract log
is scored by `mftool.eval.extract.score_extract`. Printed per function and hand source: medians over demos of
|t_g| and |t_f| error (frames at 15 fps), rotation error median and 95th percentile (degrees), translation
median (cm), the worst keypoint's error at t_0 and t_f (cm), target z (degrees) and origin (cm).

``--motion truth`` replaces the tracker by the simulator's /gt/tool_pose (a "tracker" backend registered by this
script, through the same plug-in point a learned tracker would use), to score the other steps alone.

Demos are cached in ``--cache`` as ``<tool>_s<seed>.mcap`` (default bench/.cache/extract).

    .venv/bin/python bench/extract_quality.py [--seeds 0 1] [--tools-per-function 2] [--functions pour cut] \
        [--hands log estimated] [--motion tracker|truth] [--size 320x180] [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mftool import backends
from mftool.eval.extract import score_extract
from mftool.functions import FUNCTIONS
from mftool.geometry import se3
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.log.writer import LogWriter
from mftool.perception.track import ToolTracker, TrackStep
from mftool.sim import assets
from mftool.sim.demo import DemoConfig, write_demo
from mftool.stages.extract import ExtractConfig, run_extract

TARGETS = {
    "t_g": 3,
    "t_f": 3,
    "rot_med": 5,
    "rot_p95": 10,
    "trans": 1,
    "kp_t0": 1.5,
    "kp_tf": 1.5,
    "z": 5,
    "origin": 1,
}
COLUMNS = tuple(TARGETS)


def row(s: dict) -> dict[str, float]:
    cm = 100.0
    return {
        "t_g": s["t_g_err_15fps"],
        "t_f": s["t_f_err_15fps"],
        "rot_med": s["rot_err_median_deg"],
        "rot_p95": s["rot_err_p95_deg"],
        "trans": s["trans_err_median_m"] * cm,
        "kp_t0": max(s["keypoint_err_t0_m"].values()) * cm,
        "kp_tf": max(s["keypoint_err_tf_m"].values()) * cm,
        "z": s["target_z_err_deg"],
        "origin": s["target_origin_err_m"] * cm,
        **{f"{k}_t0": v * cm for k, v in s["keypoint_err_t0_m"].items()},
        **{f"{k}_tf": v * cm for k, v in s["keypoint_err_tf_m"].items()},
    }


def without_hands(src: Path, dst: Path) -> Path:
    """``src`` without /hand/keypoints (so extract estimates the hand)."""
    if not dst.exists():
        with LogReader(src) as r, LogWriter(dst) as w:
            for raw in r.iter_raw():
                if raw.channel.topic != "/hand/keypoints":
                    w.copy(raw)
    return dst


def truth_tracker(demo: Path):
    """A "tracker" backend factory that replays the demo's true tool motion (camera frame)."""
    with LogReader(demo) as r:
        T = np.stack([convert.from_pose(m.proto.pose) for m in r.read("/gt/tool_pose")])
    M = T @ se3.inverse(T[0])

    class TruthTracker(ToolTracker):
        def update(self, rgb, depth_m, exclude=None, hand=None, hand_side=None) -> TrackStep:
            i = len(self._truth) + 1
            step = TrackStep(
                i, M[i], "tracked", 0, 1.0, 0.0, 1.0, self.mask(M[i], depth_m), "simulator truth"
            )
            self._truth.append(step)
            return step

        def finish(self) -> list[TrackStep]:
            first = TrackStep(0, np.eye(4), "reference", 0, 1.0, 0.0, 1.0, self.mask(np.eye(4)), "")
            return [first, *self._truth]

    def factory(**kw):
        tracker = TruthTracker(**kw)
        tracker._truth = []
        return tracker

    return factory


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--functions", nargs="+", default=list(FUNCTIONS))
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--tools-per-function", type=int, default=2)
    ap.add_argument("--hands", nargs="+", default=["log", "estimated"], choices=["log", "estimated"])
    ap.add_argument("--motion", default="tracker", choices=["tracker", "truth"])
    ap.add_argument("--size", default="320x180")
    ap.add_argument("--cache", type=Path, default=Path(__file__).parent / ".cache" / "extract")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    width, height = (int(x) for x in args.size.split("x"))
    args.cache.mkdir(parents=True, exist_ok=True)
    results: dict[str, list[dict]] = {}
    for function in args.functions:
        tools = [e for e in assets.catalog() if e.role == "tool" and e.function == function]
        for entry in tools[: args.tools_per_function]:
            for seed in args.seeds:
                demo = args.cache / f"{entry.name}_s{seed}.mcap"
                if not demo.exists():
                    config = DemoConfig(
                        function=function,
                        tool=entry.name,
                        target=entry.default_target,
                        seed=seed,
                        fps=15.0,
                        width=width,
                        height=height,
                        particles=0,
                    )
                    write_demo(demo, config)
                config = ExtractConfig()
                if args.motion == "truth":
                    backends.register("tracker", "sim-truth", truth_tracker(demo))
                    config = ExtractConfig(tracker="sim-truth")
                for hands in args.hands:
                    src = demo if hands == "log" else without_hands(demo, demo.with_suffix(".nohands.mcap"))
                    out = args.cache / f"{entry.name}_s{seed}.{hands}.{args.motion}.extract.mcap"
                    key = f"{function} ({hands} hands)"
                    try:
                        run_extract(src, out, config)
                        s = score_extract(demo, out).summary()
                        results.setdefault(key, []).append({"demo": demo.stem, **row(s)})
                    except Exception as exc:  # a bench reports failures and goes on
                        results.setdefault(key, []).append({"demo": demo.stem, "error": str(exc)})
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"motion from the {args.motion}; demos {args.size} at 15 fps, seeds {args.seeds}")
    print(f"{'function (hands)':26} {'demos':>5} " + " ".join(f"{c:>7}" for c in COLUMNS))
    print(f"{'target':26} {'':>5} " + " ".join(f"{TARGETS[c]:>7}" for c in COLUMNS))
    for key, rows in results.items():
        ok = [r for r in rows if "error" not in r]
        med = {c: float(np.median([r[c] for r in ok])) if ok else float("nan") for c in COLUMNS}
        print(f"{key:26} {len(ok):>5} " + " ".join(f"{med[c]:7.2f}" for c in COLUMNS))
        for r in rows:
            if "error" in r:
                print(f"  {r['demo']}: error: {r['error']}")
    print(
        "units: t_g, t_f frames at 15 fps; rot degrees; trans, kp, origin cm; z degrees (medians over demos);"
    )
    print("kp_t0, kp_tf: the worst of p_func, p_grasp, p_center (per keypoint in --json)")


if __name__ == "__main__":
    main()

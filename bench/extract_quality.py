"""Issue 8's quality table: `mftool extract` against the simulator's ground truth, per function.

For each function, each of its tools (``--tools-per-function``, in `mftool sim tools` order), each layout seed,
with and without /hand/keypoints in the demo (without: the default hand backend runs), a `mftool sim demo` at 15
fps with sensor depth noise is extracted and scored by `mftool.eval.extract.score_extract`. Printed per function:
medians over demos of |t_g| and |t_f| error (frames at 15 fps), rotation error median and 95th percentile
(degrees), translation median (cm), keypoint errors at t_0 and t_f (cm, worst of the three), target z (degrees)
and origin (cm), against the targets. Demos are cached in ``--cache`` (default bench/.cache/extract).

    .venv/bin/python bench/extract_quality.py [--seeds 0 1] [--tools-per-function 2] [--functions pour cut] [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mftool.eval.extract import score_extract
from mftool.functions import FUNCTIONS
from mftool.sim import assets
from mftool.sim.demo import DemoConfig, write_demo
from mftool.stages.extract_log import run_extract

TARGETS = {"t_g": 3, "t_f": 3, "rot_med": 5, "rot_p95": 10, "trans": 1, "kp": 1.5, "z": 5, "origin": 1}
COLUMNS = ("t_g", "t_f", "rot_med", "rot_p95", "trans", "kp_t0", "kp_tf", "z", "origin")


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
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--functions", nargs="+", default=list(FUNCTIONS))
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    ap.add_argument("--tools-per-function", type=int, default=2)
    ap.add_argument("--hands", nargs="+", default=["log", "estimated"], choices=["log", "estimated"])
    ap.add_argument("--cache", type=Path, default=Path(__file__).parent / ".cache" / "extract")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    results: dict[str, list[dict]] = {}
    for function in args.functions:
        tools = [e for e in assets.catalog() if e.role == "tool" and e.function == function]
        for entry in tools[: args.tools_per_function]:
            tool = entry.name
            for seed in args.seeds:
                for hands in args.hands:
                    name = f"{function}_{tool}_s{seed}_{hands}"
                    demo = args.cache / f"{name}.mcap"
                    if not demo.exists():
                        write_demo(
                            demo,
                            DemoConfig(
                                function=function, tool=tool, seed=seed, hand_keypoints=hands == "log"
                            ),
                        )
                    out = args.cache / f"{name}.extract.mcap"
                    try:
                        run_extract(demo, out)
                        s = score_extract(demo, out).summary()
                        results.setdefault(function, []).append({"demo": name, **row(s)})
                    except Exception as exc:  # a bench reports failures and goes on
                        results.setdefault(function, []).append({"demo": name, "error": str(exc)})
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"{'function':8} {'demos':>5} " + " ".join(f"{c:>7}" for c in COLUMNS))
    print(f"{'target':8} {'':>5} " + " ".join(f"{TARGETS.get(c, TARGETS['kp']):>7}" for c in COLUMNS))
    for function, rows in results.items():
        ok = [r for r in rows if "error" not in r]
        med = {c: float(np.median([r[c] for r in ok])) if ok else float("nan") for c in COLUMNS}
        print(f"{function:8} {len(ok):>5} " + " ".join(f"{med[c]:7.2f}" for c in COLUMNS))
        for r in rows:
            if "error" in r:
                print(f"  {r['demo']}: error: {r['error']}")
    print(
        "units: t_g, t_f frames at 15 fps; rot degrees; trans, kp, origin cm; z degrees (medians over demos)"
    )


if __name__ == "__main__":
    main()

"""`mftool align` against the expert's function keyframe, per function and test tool.

Scenes: ``--scenes sample`` takes ``sample_logs/<function>_scene.mcap``; ``--scenes all`` the four other tools
of each function (two instance, two category; `mftool sim tools`) in ``--layouts`` fresh robot scenes each
(`mftool sim scene`, 640x360, layout seeds 1..N, cached in ``--cache``). Each scene gets a transfer-shaped log
from its ground truth (`mftool.eval.align.stand_in_transfer`: the true target frame, the true K_R^0, the depth
points in /masks), with the demo side (``sample_logs/<function>_demo.mcap``) taken two ways:

- ``extract``: what `mftool extract` writes (the whole method up to align);
- ``truth``: what `mftool eval gt-extract` writes (the demo's ground truth), to score align alone.

Then `mftool align` runs with its defaults and `mftool.eval.align.score_align` compares its Pi_func with the
expert plan (`mftool.sim.oracle`) at the expert's t_f, as the tool's rigid motion from rest in the base frame:
how far the tool's true function point lands from the expert's (cm) and the angle between the two rotations
(degrees). Also printed: whether the accepted candidate was valid, how many candidates were tried, the
target's symmetry, and whether the geometric evaluator accepts the expert's own keyframe (a false rejection
where it does not).

    PYTHONPATH=$PWD .venv/bin/python bench/align.py [--scenes sample|all] [--layouts 2] [--functions pour cut] \
        [--demo extract truth] [--cache bench/.cache/align] [--json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np

from mftool.eval.align import expert_state, score_align, stand_in_transfer
from mftool.eval.gt_extract import write_gt_extract
from mftool.functions import FUNCTIONS
from mftool.sim.assets import catalog
from mftool.stages.align import GeometricEvaluator, run_align
from mftool.stages.extract import run_extract

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_logs"


def _scenes(function: str, which: str, layouts: int, cache: Path) -> list[Path]:
    if which == "sample":
        return [SAMPLES / f"{function}_scene.mcap"]
    tools = [e.name for e in catalog() if e.role == "tool" and e.function == function and e.level != "demo"]
    out = []
    for tool in tools:
        for seed in range(1, layouts + 1):
            path = cache / f"{function}_{tool}_l{seed}.mcap"
            if not path.exists():
                cmd = [sys.executable, "-m", "mftool.cli.main", "sim", "scene", "--function", function]
                cmd += ["--tool", tool, "--layout-seed", str(seed), "-o", str(path)]
                subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
            out.append(path)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", choices=["sample", "all"], default="sample")
    ap.add_argument("--layouts", type=int, default=2)
    ap.add_argument("--functions", nargs="+", default=list(FUNCTIONS), choices=FUNCTIONS)
    ap.add_argument("--demo", nargs="+", default=["extract", "truth"], choices=["extract", "truth"])
    ap.add_argument("--cache", type=Path, default=ROOT / "bench" / ".cache" / "align")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for f in args.functions:
            demo = SAMPLES / f"{f}_demo.mcap"
            extracts = {s: Path(tmp) / f"{f}.{s}.extract.mcap" for s in args.demo}
            if "extract" in extracts:
                run_extract(demo, extracts["extract"])
            if "truth" in extracts:
                write_gt_extract(demo, extracts["truth"])
            for scene in _scenes(f, args.scenes, args.layouts, args.cache):
                for source in args.demo:
                    transfer = Path(tmp) / f"{scene.stem}.{source}.transfer.mcap"
                    out = Path(tmp) / f"{scene.stem}.{source}.align.mcap"
                    stand_in_transfer(extracts[source], scene, transfer)
                    summary = run_align(transfer, out)
                    expert = GeometricEvaluator()(expert_state(scene, transfer))
                    rows.append(
                        {
                            "demo": source,
                            "symmetry": summary.symmetry,
                            "expert_valid": expert.valid,
                            "expert_verdict": expert.reason,
                            **asdict(score_align(scene, out)),
                        }
                    )
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(
        "| function | scene | test tool | demo side | point (cm) | rotation (deg) | valid | candidates | symmetry | expert accepted |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['function']} | {r['scene']} | {r['tool']} | {r['demo']} | {100 * r['point_err_m']:.1f} "
            f"| {r['rot_err_deg']:.1f} | {'yes' if r['valid'] else 'no'} | {r['candidates']} | {r['symmetry']} "
            f"| {'yes' if r['expert_valid'] else 'no: ' + r['expert_verdict']} |"
        )
    print(
        "\nmedians per function and demo side: point cm, rotation deg, share valid, share of expert keyframes accepted"
    )
    for f in args.functions:
        for source in args.demo:
            sel = [r for r in rows if r["function"] == f and r["demo"] == source]
            if sel:
                print(
                    f"  {f:6s} {source:8s} n={len(sel):2d}  point {100 * np.median([r['point_err_m'] for r in sel]):5.1f}"
                    f"  rot {np.median([r['rot_err_deg'] for r in sel]):6.1f}  valid {np.mean([r['valid'] for r in sel]):.2f}"
                    f"  expert accepted {np.mean([r['expert_valid'] for r in sel]):.2f}"
                )


if __name__ == "__main__":
    main()

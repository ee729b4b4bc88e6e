"""`mftool align` against the expert's function keyframe on the bundled sample scenes, per function.

For each function, ``sample_logs/<function>_scene.mcap`` (a robot scene whose tool is another tool of the
function than the demo's) gets a transfer-shaped log from its ground truth (`mftool.eval.align.stand_in_transfer`:
the true target frame, the true K_R^0, the depth points in /masks), with the demo side taken two ways:

- ``extract``: what `mftool extract sample_logs/<function>_demo.mcap` writes (the whole method up to align);
- ``truth``: the demo's own ground truth (Pi_H^t and K_H^t from /gt/), to score align alone.

Then `mftool align` runs with its defaults and `mftool.eval.align.score_align` compares its Pi_func with the
expert plan (`mftool.sim.oracle`) at the expert's t_f, as the tool's rigid motion from rest in the base frame:
how far the tool's true function point lands from the expert's (cm) and the angle between the two rotations
(degrees). Also printed: whether the accepted candidate was valid, how many candidates were tried, and the
target's symmetry.

    PYTHONPATH=$PWD .venv/bin/python bench/align.py [--functions pour cut] [--demo extract truth] [--json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from dataclasses import asdict
from pathlib import Path

from mftool.eval.align import score_align, stand_in_transfer
from mftool.functions import FUNCTIONS
from mftool.stages.align import run_align
from mftool.stages.extract import run_extract

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--functions", nargs="+", default=list(FUNCTIONS), choices=FUNCTIONS)
    ap.add_argument("--demo", nargs="+", default=["extract", "truth"], choices=["extract", "truth"])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for f in args.functions:
            demo, scene = SAMPLES / f"{f}_demo.mcap", SAMPLES / f"{f}_scene.mcap"
            for source in args.demo:
                extract = None
                if source == "extract":
                    extract = Path(tmp) / f"{f}.extract.mcap"
                    run_extract(demo, extract)
                transfer, out = (
                    Path(tmp) / f"{f}.{source}.transfer.mcap",
                    Path(tmp) / f"{f}.{source}.align.mcap",
                )
                stand_in_transfer(demo, scene, transfer, extract_path=extract)
                summary = run_align(transfer, out)
                rows.append({"demo": source, "symmetry": summary.symmetry, **asdict(score_align(scene, out))})
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(
        "| function | test tool | demo side | point (cm) | rotation (deg) | valid | candidates | symmetry |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['function']} | {r['tool']} | {r['demo']} | {100 * r['point_err_m']:.1f} | {r['rot_err_deg']:.1f} "
            f"| {'yes' if r['valid'] else 'no'} | {r['candidates']} | {r['symmetry']} |"
        )


if __name__ == "__main__":
    main()

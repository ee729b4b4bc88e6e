"""Issue 10's function point transfer quality: `mftool transfer` against the simulator's ground truth.

For each function, the demo tool's `mftool sim demo` (640x360, 7.5 fps, no particles) is extracted once
(`mftool extract`), and its keypoints are transferred to every other tool of that function (`mftool sim tools`:
two instance, two category) in ``--seeds`` layouts of `mftool sim scene`; ``--spatial`` adds the demo tool
itself in new layouts. Each transfer is scored by `mftool.eval.transfer`: the 3D error of q_func and q_grasp
(cm), the share of q_grasp on the tool's handle part and the AKD of q_func in pixels (q_func and its ground
truth projected into the scene image), with AP@15/30/45, printed per function and tool and over all, next to the paper's table 1: at the scenes' own
640x360 and, for the comparison with the paper's 1280x720 images, as the same camera would give at 1280 wide.

``--demo-keypoints truth`` replaces the extract log's frame-0 keypoints by the demo's /gt/keypoints, to score
transfer apart from extract's errors. The Spearman correlation of q_func's confidence with its 3D error says how
far the confidence can be trusted. Logs are cached in ``--cache`` (default /tmp/transfer_cache).

    .venv/bin/python bench/transfer.py [--functions pour cut] [--seeds 0 1 2] [--spatial]
        [--demo-keypoints extract|truth] [--correspondence geometric|registered] [--json]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from mftool.eval.transfer import PAPER_DEMO_VLM_DSC, TransferScore, score_scene, summary, truth_demo
from mftool.functions import FUNCTIONS
from mftool.log import convert
from mftool.log.reader import LogReader
from mftool.sim import assets
from mftool.sim.demo import DemoConfig, write_demo
from mftool.sim.scene import SceneConfig, write_scene
from mftool.stages.extract import run_extract
from mftool.stages.transfer import read_demo


def demo_extract(cache: Path, function: str, tool: str, target: str) -> tuple[Path, Path]:
    """The demo log and its extract log for ``function``'s demo ``tool``, made once."""
    demo, ext = cache / f"{function}_demo.mcap", cache / f"{function}_demo.extract.mcap"
    if not demo.exists():
        write_demo(
            demo,
            DemoConfig(
                function=function, tool=tool, target=target, fps=7.5, width=640, height=360, particles=0
            ),
        )
    if not ext.exists():
        run_extract(demo, ext)
    return demo, ext


def scene(cache: Path, function: str, tool: str, target: str, seed: int) -> Path:
    path = cache / "scenes" / f"{tool}_s{seed}.mcap"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        write_scene(path, SceneConfig(function=function, tool=tool, target=target, layout_seed=seed))
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--functions", nargs="+", default=list(FUNCTIONS))
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--spatial", action="store_true", help="also the demo tool itself in new layouts")
    ap.add_argument("--demo-keypoints", default="extract", choices=["extract", "truth"])
    ap.add_argument("--correspondence", default="geometric", help="the keypoint_transfer backend to score")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/transfer_cache"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    rows = []
    for function in args.functions:
        tools = [e for e in assets.catalog() if e.role == "tool" and e.function == function]
        (demo_entry,) = [e for e in tools if e.level == "demo"]
        demo_log, ext = demo_extract(args.cache, function, demo_entry.name, demo_entry.default_target)
        with LogReader(ext) as reader:
            demo = read_demo(reader)
            if args.demo_keypoints == "truth":
                T = convert.from_frame_transform(reader.read("/extract/target_frame")[0].proto)
                demo = truth_demo(demo, demo_log, T)
        for entry in tools:
            if entry.level == "demo" and not args.spatial:
                continue
            for seed in args.seeds:
                path = scene(args.cache, function, entry.name, entry.default_target, seed)
                try:
                    s = score_scene(demo, path, correspondence=args.correspondence)
                    rows.append({"level": entry.level, **asdict(s)})
                except Exception as exc:  # a bench reports failures and goes on
                    rows.append(
                        {"level": entry.level, "function": function, "tool": entry.name, "error": str(exc)}
                    )
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    ok = [r for r in rows if "error" not in r]
    print(
        f"correspondence {args.correspondence}; demo keypoints from the {args.demo_keypoints}; scenes 640x360, layout seeds {args.seeds}"
    )
    head = ("func cm", "grasp cm", "AKD px", "conf f", "conf g")
    print(f"{'function':9} {'tool':17} {'level':9} " + " ".join(f"{h:>8}" for h in head))
    for function in args.functions:
        for tool in dict.fromkeys(r["tool"] for r in rows if r["function"] == function):
            rs = [r for r in ok if r["tool"] == tool]
            if not rs:
                continue
            med = {k: float(np.median([r[k] for r in rs])) for k in rs[0] if isinstance(rs[0][k], float)}
            print(
                f"{function:9} {tool:17} {rs[0]['level']:9} {100 * med['err_func_m']:8.1f} "
                f"{100 * med['err_grasp_m']:8.1f} {np.mean([r['akd_px'] for r in rs]):7.1f} "
                f"{med['confidence_func']:6.2f} {med['confidence_grasp']:6.2f}"
            )
    for r in rows:
        if "error" in r:
            print(f"  {r['function']} {r['tool']}: error: {r['error']}")
    print()
    print(
        f"{'':27} {'scenes':>6} {'AKD px':>7} {'AP@15':>6} {'AP@30':>6} {'AP@45':>6} {'func cm':>8} {'grasp cm':>8}"
        f" {'handle %':>8}"
    )
    groups = {f: [r for r in ok if r["function"] == f] for f in args.functions}
    groups.update({lv: [r for r in ok if r["level"] == lv] for lv in ("demo", "instance", "category")})
    groups["all"] = ok
    for name, rs in groups.items():
        if not rs:
            continue
        scores = [TransferScore(**{k: v for k, v in r.items() if k != "level"}) for r in rs]
        for width, label in ((None, "640"), (1280, "1280")):
            s = summary(scores, at_width_px=width)
            print(
                f"{name + ' @' + label:27} {int(s['n']):6d} {s['akd_px']:7.1f} {s['ap15']:6.1f} {s['ap30']:6.1f} "
                f"{s['ap45']:6.1f} {s['func_cm']:8.1f} {s['grasp_cm']:8.1f} {s['on_handle']:8.0f}"
            )
    if len(ok) > 2:
        rho = spearmanr([r["confidence_func"] for r in ok], [r["err_func_m"] for r in ok])[0]
        print(
            f"confidence_func vs q_func's 3D error: Spearman {rho:+.2f} (negative: higher confidence, smaller error)"
        )
    p = PAPER_DEMO_VLM_DSC
    print(
        f"{'paper table 1, Demo+VLM+DSC':27} {'150':>6} {p['akd_px']:7.1f} {p['ap15']:6.1f} {p['ap30']:6.1f} "
        f"{p['ap45']:6.1f}   (real images at 1280x720)"
    )


if __name__ == "__main__":
    main()

"""The whole method's measured quality (issue 10): for each function, the demo tool's sample demo
(sample_logs/F_demo.mcap, extracted once) transferred to each of the function's four other tools (two instance,
two category) in ``--layouts`` fresh scenes (layout seeds 0..N-1), through transfer, align, plan and
``mftool sim check``, beside the expert's plan on the same scene. Prints per function and tool:

- function point transfer: q_func and its ground truth projected into the scene image (640x360; the paper's
  images are 1280 wide, so its pixels are twice these: both are printed), AKD in pixels and AP@15/30/45, next
  to the paper's table 1 (Demo+VLM+DSC: AKD 18.54 px, AP 51.3 / 85.8 / 94.4 %);
- q_grasp: its median 3D error (cm) and the share of scenes where it lies on the tool's handle part (the part
  `sim check`'s handle gate asks the fingers to hold);
- the method's successes, and where it stopped otherwise (the stage and its first words);
- the expert's successes on the same scenes;

then the same per level (instance, category). Scenes are cached in ``--cache``; the sample
demo is extracted afresh once per run (a cached extract log would score an older extract).
``--demo truth`` replaces `mftool extract` by the demo's ground truth (`mftool eval gt-extract`): the later
stages measured apart from extract's errors.

    .venv/bin/python bench/pipeline.py [--layouts 5] [--function pour] [--demo extract|truth]
        [--cache /tmp/mftool_pipeline] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

from tqdm import tqdm

from mftool.errors import MftoolError
from mftool.eval.gt_extract import write_gt_extract
from mftool.eval.transfer import TransferScore, score_log, summary
from mftool.functions import FUNCTIONS
from mftool.sim import assets, checks, oracle
from mftool.sim.physics import PhysicsConfig
from mftool.sim.scene import SceneConfig, write_scene
from mftool.stages.align import run_align
from mftool.stages.extract import run_extract
from mftool.stages.plan import run_plan
from mftool.stages.transfer import run_transfer

ROOT = Path(__file__).resolve().parents[1]
PAPER = "paper table 1 (Demo+VLM+DSC, 1280 px): AKD 18.54 px, AP 51.3 / 85.8 / 94.4 %"
PHYSICS = PhysicsConfig()


def _method(extract_log: Path, scene_log: Path, work: Path) -> tuple[str, TransferScore | None]:
    """Transfer, align, plan and check one scene, and q_func's score: the outcome is "success", "gate NAME:
    reason" or "judge: reason" (the check's), or "STAGE: error" (where the method stopped)."""
    stages = (("transfer", lambda: run_transfer(extract_log, scene_log, work / "transfer.mcap")),)
    stages += (("align", lambda: run_align(work / "transfer.mcap", work / "align.mcap")),)
    stages += (("plan", lambda: run_plan(work / "align.mcap", work / "plan.mcap")),)
    score = None
    for name, run in stages:
        try:
            run()
        except MftoolError as exc:
            return f"{name}: {str(exc).split(': ', 1)[-1][:70]}", score
        if name == "transfer":
            score = score_log(work / "transfer.mcap", scene_log)
    report = checks.check_logs(scene_log, work / "plan.mcap", config=PHYSICS)
    if report.success:
        return "success", score
    if report.reason.startswith("Not executable ("):
        return f"gate {report.reason.split('(')[1].split(')')[0]}: {report.reason}", score
    return f"judge: {report.reason}", score


def _expert(scene_log: Path, work: Path) -> bool:
    oracle.write_oracle(scene_log, work / "expert.mcap")
    return bool(checks.check_logs(scene_log, work / "expert.mcap", config=PHYSICS).success)


def run(functions: tuple[str, ...], layouts: int, cache: Path, demo: str = "extract") -> list[dict]:
    """One row per (function, tool, layout); ``demo`` "extract" or "truth" (gt-extract)."""
    rows = []
    tools = [
        e for e in assets.catalog() if e.role == "tool" and e.function in functions and e.level != "demo"
    ]
    work = [(e, s) for e in tools for s in range(layouts)]
    extracted: set[str] = set()
    for e, seed in tqdm(work, desc="pipeline", file=sys.stderr):
        folder = cache / e.function
        folder.mkdir(parents=True, exist_ok=True)
        extract_log = folder / f"demo.{demo}.mcap"
        if e.function not in extracted:  # once per run: a cached extract log would score an older extract
            extracted.add(e.function)
            make = run_extract if demo == "extract" else write_gt_extract
            make(ROOT / "sample_logs" / f"{e.function}_demo.mcap", extract_log)
        scene_log = folder / f"{e.name}_{seed}.scene.mcap"
        if not scene_log.exists():
            config = SceneConfig(function=e.function, tool=e.name, target=e.default_target, layout_seed=seed)
            write_scene(scene_log, config)
        out = folder / f"{e.name}_{seed}.{demo}"
        out.mkdir(exist_ok=True)
        outcome, score = _method(extract_log, scene_log, out)
        rows.append(
            {
                "function": e.function,
                "tool": e.name,
                "level": e.level,
                "layout": seed,
                "method": outcome,
                "expert": _expert(scene_log, out),
                "score": None if score is None else score.__dict__,
            }
        )
    return rows


def _line(label: str, rows: list[dict]) -> str:
    scores = [TransferScore(**r["score"]) for r in rows if r["score"]]
    s, s2 = summary(scores), summary(scores, at_width_px=1280)
    ok = sum(r["method"] == "success" for r in rows)
    expert = sum(r["expert"] for r in rows)
    akd = (
        f"{s['akd_px']:6.1f} {s['ap15']:4.0f} {s['ap30']:4.0f} {s['ap45']:4.0f} | {s2['akd_px']:6.1f}"
        f" {s2['ap15']:4.0f} {s2['ap30']:4.0f} {s2['ap45']:4.0f} | {s['grasp_cm']:5.1f} {s['on_handle']:4.0f}"
        if s
        else " " * 58
    )
    stops = Counter(r["method"].split(":")[0] for r in rows if r["method"] != "success")
    where = ", ".join(f"{k} {v}" for k, v in sorted(stops.items()))
    n = len(rows)
    return f"{label:<26} {akd}   {ok:>2}/{n:<2}  {expert:>2}/{n:<2}  {where}"


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--layouts", type=int, default=5, help="fresh layouts per tool")
    parser.add_argument("--function", choices=FUNCTIONS, action="append", help="only these functions")
    parser.add_argument(
        "--demo",
        choices=("extract", "truth"),
        default="extract",
        help="the demo side: extract or ground truth",
    )
    parser.add_argument(
        "--cache", type=Path, default=Path("/tmp/mftool_pipeline"), help="scene and log cache"
    )
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = parser.parse_args()
    rows = run(tuple(args.function or FUNCTIONS), args.layouts, args.cache, args.demo)
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(PAPER)
    print(
        f"{'':<26} {'q_func @640: AKD AP15 AP30 AP45':>30} | {'@1280':<23} | q_grasp cm, % on handle"
        "   method  expert  stopped at"
    )
    for function in dict.fromkeys(r["function"] for r in rows):
        of = [r for r in rows if r["function"] == function]
        for tool in dict.fromkeys(r["tool"] for r in of):
            at = [r for r in of if r["tool"] == tool]
            print(_line(f"{function} {tool} ({at[0]['level']})", at))
        for level in ("instance", "category"):
            print(_line(f"{function} {level}", [r for r in of if r["level"] == level]))
        print()
    for level in ("instance", "category"):
        print(_line(f"all {level}", [r for r in rows if r["level"] == level]))
    print(_line("all", rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""How long `mftool extract` takes on a 54-frame 1280x720 RGB-D demo (issue 8's speed target: at most 10 s on
the 2-core machine), and where the time goes.

The demo is `mftool sim demo --preset kinect-720p --no-hand-keypoints` (sensor depth noise, so the hand comes from
the default hand backend), at the frame rate that makes the whole demo 54 frames long. The command is timed in a
fresh process (`python -m mftool.cli.main extract ...`, imports included), best of ``--repeat``; then one
in-process run under cProfile prints the mftool steps that take the time.

    .venv/bin/python bench/extract.py [--function pour --tool mug --seed 1] [--frames 54] [--repeat 2] [--json]
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mftool.sim import assets
from mftool.sim.demo import DemoConfig, plan_demo, write_demo
from mftool.stages.extract import run_extract


def demo_config(function: str, tool: str, seed: int, frames: int) -> DemoConfig:
    """The kinect-720p demo whose whole length is ``frames`` frames (its fps chosen for that)."""
    target = next(e.default_target for e in assets.catalog() if e.name == tool)
    probe = DemoConfig(
        function=function,
        tool=tool,
        target=target,
        seed=seed,
        preset="kinect-720p",
        fps=15.0,
        hand_keypoints=False,
    )
    duration_s = len(plan_demo(probe).T_tool) / 15.0
    fps = round(frames / duration_s, 4)
    for _ in range(20):  # frame counts round; nudge the rate until the demo has exactly ``frames``
        config = dataclasses.replace(probe, fps=fps)
        n = len(plan_demo(config).T_tool)
        if n == frames:
            return config
        fps *= frames / n
    return config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--function", default="pour")
    ap.add_argument("--tool", default="mug")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--frames", type=int, default=54)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        demo, out = Path(tmp, "demo.mcap"), Path(tmp, "demo.extract.mcap")
        config = demo_config(args.function, args.tool, args.seed, args.frames)
        write_demo(demo, config)
        cmd = [sys.executable, "-m", "mftool.cli.main", "extract", str(demo), "-o", str(out), "--json"]
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            done = subprocess.run(cmd, capture_output=True, text=True, check=False)
            times.append(time.perf_counter() - t)
            if done.returncode != 0:
                sys.exit(f"mftool extract failed: {done.stderr.strip()}")
        summary = json.loads(done.stdout)
        profile = cProfile.Profile()
        profile.runcall(run_extract, demo, out)
        stats = pstats.Stats(profile)
        rows = sorted(
            ((v[3], f"{Path(k[0]).name}:{k[2]}") for k, v in stats.stats.items() if "mftool" in k[0]),
            reverse=True,
        )[:12]
    best = min(times)
    report = {
        "demo": f"{args.function}/{args.tool} seed {args.seed}, {summary['frames']} frames 1280x720 at {config.fps:.2f} fps",
        "seconds": round(best, 2),
        "frames_per_second": round(summary["frames"] / best, 1),
        "target_s": 10.0,
        "tracked": summary["tracked"],
        "bridged": summary["bridged"],
        "hands": summary["hands"],
        "cumulative_s": {name: round(t, 2) for t, name in rows},
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"{report['demo']}")
    print(
        f"mftool extract: {best:.2f} s ({report['frames_per_second']} frames/s; target <= 10 s), all runs {[round(t, 2) for t in times]}"
    )
    print(f"tracked {summary['tracked']}, bridged {summary['bridged']}; hands {summary['hands']}")
    print("where the time goes (in-process, cumulative s, under cProfile):")
    for t, name in rows:
        print(f"  {t:7.2f}  {name}")


if __name__ == "__main__":
    main()

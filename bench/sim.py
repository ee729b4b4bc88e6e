"""Simulator benchmark: RGB-D render time, physics check wall time, and the oracle sweep over all tools.

1. ``mftool.sim.render.render`` of a scene's tool and target (table included) at 640x480 and 1280x720: best
   of ``--repeat`` frames, in ms per frame (targets: 640x480 < 50 ms).
2. ``mftool.sim.checks.check`` of the oracle plan for each function's demo tool on its default target
   (layout seed 0), wall time in s, pinned to one core (target: pour < 3 s).
3. ``--sweep``: for every tool of ``mftool sim tools`` and its default target, ``--layouts`` scene logs
   (``mftool.sim.scene.write_scene``, layout seeds 0..N-1), the oracle plan and the negative controls of
   ``mftool.sim.controls`` that apply to the tool's function (the judges': a touch, a plunge, a tap, a dab,
   a stroke in the air, ...; the execution gates': played 4x too fast, a late grasp, a spun hand, off the
   tool, held by the function part, a closed hand, a hand open beyond its range): one table per function of
   oracle successes (with its peak end-effector speed, turn rate and accelerations, and its smallest margin
   per judged figure: the figure over its threshold, or its ceiling over the figure,
   ``mftool.sim.judges.margins``, the least over the layouts) and, per control, failures per tool. Done
   means the oracle succeeds in 10 of 10 layouts for every tool with margins >= 2, at every --dt the check
   accepts, and every control fails in every layout. The sweep runs at each ``--dt`` given (by default both
   ends of ``mftool.sim.checks.DT_RANGE_S``, the time steps the CLI accepts): one table per time step, then
   every trial whose verdict differs between them.

    .venv/bin/python bench/sim.py [--repeat 5] [--dt 0.002] [--json]
    .venv/bin/python bench/sim.py --sweep [--layouts 10] [--jobs 2] [--dt 0.001 --dt 0.002] [--no-negatives]
        [--function pour] [--tool ladle] [--control too_fast] [--no-oracle]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from tqdm import tqdm

from mftool.log import convert
from mftool.sim import assets, camera, checks, controls, gates, oracle, scenelog
from mftool.sim.judges import CEILINGS, THRESHOLDS, margins
from mftool.sim.physics import PhysicsConfig, scene_layout
from mftool.sim.render import render
from mftool.sim.scene import TABLE, SceneConfig, write_scene
from mftool.sim.trajectory import ee_samples

FUNCTIONS = ("pour", "cut", "scoop", "brush", "pound")
#: The expert's peak end-effector rates (the limits gate's metrics) the sweep reports, with their headings.
PEAKS = {
    "ee_peak_speed": "m/s",
    "ee_peak_turn_rate": "rad/s",
    "ee_peak_accel": "m/s^2",
    "ee_peak_angular_accel": "rad/s^2",
}
SIZES = ((640, 480), (1280, 720))


def _one_core() -> None:
    """Pin this process to one core, as the targets are stated for one core."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def _report(function: str, scene_path: Path, plan: oracle.Plan, kind: str, dt_s: float):
    scene, _ = scenelog.read_scene(scene_path)
    p = plan if kind == "oracle" else controls.control(plan, kind)
    grasp = oracle.grasp_message(p, 0)
    traj = convert.se3_trajectory(p.t_s, p.T_base_from_ee, p.keyframes, "base", "end_effector", 0)
    return checks.check(function, scene, grasp, traj, config=PhysicsConfig(dt_s=dt_s))


def _scene(folder: Path, function: str, tool: str, target: str, seed: int) -> tuple[Path, oracle.Plan]:
    path = folder / f"{tool}_{seed}.mcap"
    write_scene(path, SceneConfig(function=function, tool=tool, target=target, layout_seed=seed))
    return path, oracle.oracle_plan(scenelog.read_scene(path)[0])


def bench_render(repeat: int) -> dict[str, float]:
    """Best ms per frame for each size, for the pour demo tool and its bowl placed by a scene layout."""
    tool, target = assets.build("mug"), assets.build("bowl")
    with tempfile.TemporaryDirectory() as tmp:
        path, _ = _scene(Path(tmp), "pour", "mug", "bowl", 0)
        scene, _ = scenelog.read_scene(path)
    poses = [convert.from_pose(o.pose) for o in scene.objects]
    meshes = [(assets.render_mesh(tool), poses[0]), (assets.render_mesh(target), poses[1])]
    out = {}
    for w, h in SIZES:
        K, T = camera.intrinsics(w, h), camera.scene_camera()
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            render(meshes, K, T, w, h, table=TABLE)
            times.append(time.perf_counter() - t0)
        out[f"render_{w}x{h}_ms"] = 1000 * min(times)
    return out


def bench_checks(dt_s: float) -> dict[str, float]:
    """Wall time (s) of the oracle's check for each function's demo tool, on one core."""
    demo = {e.function: e for e in assets.catalog() if e.role == "tool" and e.level == "demo"}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for function in FUNCTIONS:
            e = demo[function]
            path, plan = _scene(Path(tmp), function, e.name, e.default_target, 0)
            t0 = time.perf_counter()
            report = _report(function, path, plan, "oracle", dt_s)
            out[f"check_{function}_s"] = time.perf_counter() - t0
            out[f"check_{function}_success"] = bool(report.success)
    return out


def _expert_gates(scene_path: Path, plan: oracle.Plan) -> gates.GateReport:
    """The execution gates alone on the expert's plan (no physics): its peak rates, cheaply."""
    tool, _, T_tool0, _ = scene_layout(scenelog.read_scene(scene_path)[0])
    traj = convert.se3_trajectory(plan.t_s, plan.T_base_from_ee, plan.keyframes, "base", "end_effector", 0)
    return gates.run_gates(gates.Execution(tool, T_tool0, oracle.grasp_message(plan, 0), *ee_samples(traj)))


def _trial(args: tuple[str, str, str, int, tuple[str, ...], float]) -> dict:
    function, tool, target, seed, kinds, dt_s = args
    _one_core()
    with tempfile.TemporaryDirectory() as tmp:
        path, plan = _scene(Path(tmp), function, tool, target, seed)
        reports = {kind: _report(function, path, plan, kind, dt_s) for kind in kinds}
        expert = reports["oracle"].metrics if "oracle" in reports else _expert_gates(path, plan).metrics
    return {
        "function": function,
        "tool": tool,
        "seed": seed,
        "dt_s": dt_s,
        **{kind: {"success": bool(r.success), "reason": r.reason} for kind, r in reports.items()},
        "oracle_peaks": {m.name: m.value for m in expert if m.name in PEAKS},
        "oracle_margins": margins(function, {m.name: m.value for m in expert}),
    }


def sweep(
    layouts: int,
    jobs: int,
    negatives: tuple[str, ...],
    dts: tuple[float, ...],
    functions: tuple[str, ...],
    run_oracle: bool = True,
    names: tuple[str, ...] = (),
) -> list[dict]:
    """Every tool of ``functions`` (only those ``names``, when given) x ``layouts`` layout seeds x each physics
    time step of ``dts`` (s): the oracle (unless not ``run_oracle``: then only its gates, for its peak rates)
    and those of the negative controls named in ``negatives`` that apply to the tool's function."""
    tools = [
        e
        for e in assets.catalog()
        if e.role == "tool" and e.function in functions and (not names or e.name in names)
    ]
    work = [
        (
            e.function,
            e.name,
            e.default_target,
            s,
            (
                *(("oracle",) if run_oracle else ()),
                *(k for k in negatives if controls.applies(k, e.function)),
            ),
            dt_s,
        )
        for dt_s in dts
        for e in tools
        for s in range(layouts)
    ]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(tqdm(pool.map(_trial, work), total=len(work), desc="sweep", file=sys.stderr))


def sweep_table(trials: list[dict]) -> list[dict]:
    """Per time step and tool: oracle successes, its smallest margin per judged figure (figure / threshold,
    over the layouts) and, per negative control, failures, out of the layouts run."""
    rows: dict[tuple[float, str], dict] = {}
    for t in trials:
        row = rows.setdefault(
            (t["dt_s"], t["tool"]),
            {"dt_s": t["dt_s"], "function": t["function"], "tool": t["tool"], "layouts": 0, "oracle": 0},
        )
        row["layouts"] += 1
        if "oracle" in t:
            row["oracle"] += t["oracle"]["success"]
        else:
            row["oracle"] = None
        for name, value in t["oracle_peaks"].items():
            row[name] = max(row.get(name, 0.0), value)
        for name, value in t["oracle_margins"].items():
            row[f"{name}_margin"] = min(row.get(f"{name}_margin", float("inf")), value)
        for kind in controls.CONTROLS:
            if kind in t:
                row[f"{kind}_failed"] = row.get(f"{kind}_failed", 0) + (not t[kind]["success"])
    return list(rows.values())


def unstable(trials: list[dict]) -> list[dict]:
    """The (tool, layout seed, plan) whose verdict differs between the time steps swept, each with its
    verdict per time step (``{dt_s: success}``)."""
    verdicts: dict[tuple[str, int, str], dict[float, bool]] = {}
    for t in trials:
        for kind in ("oracle", *controls.CONTROLS):
            if kind in t:
                verdicts.setdefault((t["tool"], t["seed"], kind), {})[t["dt_s"]] = t[kind]["success"]
    return [
        {"tool": tool, "seed": seed, "plan": kind, "success": by_dt}
        for (tool, seed, kind), by_dt in verdicts.items()
        if len(set(by_dt.values())) > 1
    ]


def print_table(table: list[dict], dt_s: float) -> None:
    """Print the sweep's rows of time step ``dt_s``: one table per function."""
    print(
        f"dt {dt_s} s; oracle: successes, its peak end-effector rates (Panda: 1.7 m/s, 2.5 rad/s,"
        " 13 m/s^2, 25 rad/s^2) and its smallest margin per judged figure (figure / threshold, or ceiling"
        " / figure, over the layouts; done means >= 2); each negative control: failures, out of the layouts run"
    )
    table = [r for r in table if r["dt_s"] == dt_s]
    for function in dict.fromkeys(r["function"] for r in table):
        rows = [r for r in table if r["function"] == function]
        kinds = [k for k in controls.CONTROLS if f"{k}_failed" in rows[0]]
        judged = [n for n in (*THRESHOLDS[function], *CEILINGS.get(function, {})) if f"{n}_margin" in rows[0]]
        widths = [max(len(k), 5) for k in kinds]
        print(
            f"{'function':<9} {'tool':<18} {'oracle':>6} "
            + " ".join(f"{u:>7}" for u in PEAKS.values())
            + "".join(f" {n:>{len(n)}}" for n in judged)
            + " "
            + " ".join(f"{k:>{w}}" for k, w in zip(kinds, widths, strict=True))
        )
        for r in rows:
            frac = [f"{r[k + '_failed']}/{r['layouts']}" for k in kinds]
            cells = " ".join(f"{c:>{w}}" for c, w in zip(frac, widths, strict=True))
            peaks = " ".join(f"{r.get(name, float('nan')):>7.2f}" for name in PEAKS)
            margins = "".join(f" {r[n + '_margin']:>{len(n)}.2f}" for n in judged)
            oracle_cell = "-" if r["oracle"] is None else f"{r['oracle']}/{r['layouts']}"
            print(f"{function:<9} {r['tool']:<18} {oracle_cell:>6} {peaks}{margins} {cells}")
        print()


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeat", type=int, default=5, help="render frames per size; the best counts")
    parser.add_argument(
        "--dt",
        type=float,
        action="append",
        help="physics time step (s): 0.002 by default; the sweep runs at each one given (by default both"
        f" ends of the range the CLI accepts, {checks.DT_RANGE_S[0]:g} and {checks.DT_RANGE_S[1]:g})",
    )
    parser.add_argument("--sweep", action="store_true", help="run the oracle sweep over every tool")
    parser.add_argument("--layouts", type=int, default=10, help="layout seeds per tool in the sweep")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes for the sweep (one core each)")
    parser.add_argument("--no-negatives", action="store_true", help="sweep the oracle only")
    parser.add_argument(
        "--no-oracle",
        action="store_true",
        help="do not simulate the oracle (its gates still give its peak rates): a quick sweep of the gate"
        " controls, which fail before any physics",
    )
    parser.add_argument(
        "--control",
        choices=list(controls.CONTROLS),
        action="append",
        help="sweep only these negative controls",
    )
    parser.add_argument("--function", choices=FUNCTIONS, action="append", help="sweep only these functions")
    parser.add_argument("--tool", action="append", help="sweep only these tools (of the functions swept)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args()
    if args.sweep:
        dts = tuple(args.dt or (checks.DT_RANGE_S[0], checks.DT_RANGE_S[-1]))
        trials = sweep(
            args.layouts,
            args.jobs,
            () if args.no_negatives else tuple(args.control or controls.CONTROLS),
            dts,
            tuple(args.function or FUNCTIONS),
            run_oracle=not args.no_oracle,
            names=tuple(args.tool or ()),
        )
        table, differ = sweep_table(trials), unstable(trials)
        if args.json:
            print(json.dumps({"table": table, "unstable": differ, "trials": trials}, indent=2))
            return 0
        for dt_s in dts:
            print_table(table, dt_s)
        if len(dts) > 1:
            print(f"verdicts that differ between dt {', '.join(f'{d:g}' for d in dts)} s: {len(differ)}")
            for d in differ:
                by_dt = ", ".join(
                    f"{'success' if ok else 'failure'} at {dt:g}" for dt, ok in d["success"].items()
                )
                print(f"  {d['tool']} layout {d['seed']} {d['plan']}: {by_dt}")
        return 0
    _one_core()
    result = {**bench_render(args.repeat), **bench_checks((args.dt or [0.002])[-1])}
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    for key, value in result.items():
        print(f"{key:<26} {value:.3f}" if isinstance(value, float) else f"{key:<26} {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

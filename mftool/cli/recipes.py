"""Commands: run (a recipe's stages in order, with a cache; see docs/recipes.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mftool.cli._common import add_json_flag, emit_json, help_formatter

RUN_HELP = """\
Run a recipe: the stages it composes, in order, each writing OUTDIR/<step>.mcap and a record
OUTDIR/<step>.json (the sha256 of its input logs, its resolved parameters, its summary). A step whose inputs
and parameters are those of its record, and whose output is still the file it wrote, is skipped; --force
reruns everything. `-p STEP.PARAM=VALUE` overrides a parameter of a step's config (typed by its field:
-p check.dt_s=0.004, -p extract.hand_backend=none, -p extract.track.icp_iterations=40). The check step
(`mftool sim check`) applies to simulated scenes only; on another scene it is reported as not run.

RECIPE is a file (recipes/pour.yaml) or a bare name found in the clone's recipes/ folder
({names}).

stages a recipe can name (the logs each reads):
{stages}

Prints a table: step, ran / skipped / not run, seconds, key figures (a check's success and reason).

examples:
  mftool run pour --demo sample_logs/pour_demo.mcap --scene sample_logs/pour_scene.mcap -o out/pour
  mftool run recipes/cut.yaml --demo cut_demo.mcap --scene cut_scene.mcap -o out/cut -p check.dt_s=0.004
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Register this module's commands."""
    from mftool.recipe import STAGES, recipe_names

    p = sub.add_parser(
        "run",
        help="run a recipe's stages (extract, transfer, align, plan, check) with caching",
        description=RUN_HELP.format(
            names=", ".join(recipe_names()) or "none",
            stages="\n".join(f"  {s.name:<9} {', '.join(s.inputs):<16} {s.about}" for s in STAGES.values()),
        ),
        formatter_class=help_formatter,
    )
    p.add_argument("recipe", metavar="RECIPE", help="a recipe file, or a bare name (pour, cut, ...)")
    p.add_argument("--demo", type=Path, metavar="DEMO.mcap", help="the human demo log")
    p.add_argument("--scene", type=Path, metavar="SCENE.mcap", help="the robot test scene log")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUTDIR", help="folder for the steps")
    p.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        metavar="STEP.PARAM=VALUE",
        help="override a step's parameter (repeatable)",
    )
    p.add_argument("--force", action="store_true", help="rerun every step, even those unchanged")
    add_json_flag(p)
    p.set_defaults(func=run_cmd)


def run_cmd(args: argparse.Namespace) -> int:
    from mftool.log.info import format_table
    from mftool.recipe import load_recipe, result_dict, run_recipe

    recipe = load_recipe(args.recipe)

    def started(name: str) -> None:
        if sys.stderr.isatty():
            print(f"{recipe.name}: {name} ...", file=sys.stderr)

    result = run_recipe(
        recipe,
        {"demo": args.demo, "scene": args.scene},
        args.output,
        overrides=args.param,
        force=args.force,
        on_step=started,
    )
    if args.json:
        emit_json(result_dict(result))
        return 0
    print(f"{recipe.name} ({recipe.function}) in {result.out_dir}")
    rows = [(s.step, s.status, f"{s.seconds:.1f}", s.figures or s.note) for s in result.steps]
    print(format_table(("step", "status", "seconds", "figures"), rows))
    return 0
